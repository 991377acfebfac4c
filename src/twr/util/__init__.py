"""Small utilities that know nothing of robots: JSON values (:mod:`.serialise`), progress bars
(:mod:`.progress`), whole output folders (:mod:`.outputs`), the source tree's commit
(:mod:`.provenance`) and the local web server of ``twr web`` (:mod:`.webserver`)."""
