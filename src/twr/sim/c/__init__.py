"""The binding of libtwr (csrc/): its cffi calls (:mod:`.binding`, :mod:`.reaction`), the checks
of every argument handed to C (:mod:`.checks`) and the one list of its sources
(:mod:`.sources`)."""
