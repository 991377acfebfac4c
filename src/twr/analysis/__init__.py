"""What is measured or certified of runs and loops: performance metrics (:mod:`.metrics`), the
certified and empirical regions (:mod:`.region`) and the LQR's sums-of-squares certificate
(:mod:`.sos`, :mod:`.sos_region`), stability margins (:mod:`.margins`), the largest tilt a motor
and battery recover (:mod:`.motor_limits`), and the paper's claims with their judges
(:mod:`.claims`, :mod:`.judges`)."""
