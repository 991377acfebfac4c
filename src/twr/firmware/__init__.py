"""From a design to a board: the export folder of ``twr export-c`` (:mod:`.export`) and its
generated headers (:mod:`.config`, :mod:`.complementary`, :mod:`.kalman`), the exported firmware
run in the loop in a child process (:mod:`.sil`, :mod:`.sil_process`, :mod:`.sil_filters`), and
the Cortex-M4F image with its cycle counts (:mod:`.m4`, :mod:`.m4_trace`)."""
