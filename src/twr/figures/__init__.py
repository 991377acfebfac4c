"""Figures from result objects (pyplot-free: no backend is selected): time plots
(:mod:`.plotting`), the robot to scale and its animations (:mod:`.drawing`, :mod:`.animation`),
the region plots (:mod:`.region_plot`, :mod:`.sos_region_plot`) and controllers side by side
(:mod:`.compare`)."""
