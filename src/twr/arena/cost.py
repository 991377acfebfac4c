"""What a law costs per control step: the median wall time of one call, measured (never a
claim: it depends on the machine and its load).

- Python: the controller called on one state, ``calls`` times, the median;
- C, where the law has a twin in libtwr (the LFB laws and LQR): one ``twr_control`` call
  through the cffi binding (:func:`twr.sim.c.binding.control`), the median over the same
  number of calls; the binding's own overhead (a few hundred ns) is part of it.
"""

from __future__ import annotations

import math
import statistics
import time

import numpy as np

from twr.sim.c import binding

__all__ = ["step_times", "COST_STATE"]

#: The state a law's step is timed at: 5 deg tilt, slight motion (x m, xdot m/s, theta rad,
#: thetadot rad/s).
COST_STATE = np.array([[0.0, 0.1, math.radians(5.0), 0.05]])


def _median_call(fn, calls: int) -> float:
    times = []
    for _ in range(calls):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def step_times(ctrl, calls: int) -> dict:
    """``python`` and ``c`` (None without a C twin) median step times, s, and the calls."""
    python = _median_call(lambda: ctrl(COST_STATE, 0.0), calls)
    c = None
    if binding.available() and binding.supports(ctrl):
        c = _median_call(lambda: binding.control(ctrl, COST_STATE, 0.0), calls)
    return {"python": python, "c": c, "calls": calls}
