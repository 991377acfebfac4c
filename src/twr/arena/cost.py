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

from twr.arena.plugins import Guarded, PluginFault, first_line
from twr.sim.c import binding

__all__ = ["step_times", "COST_STATE"]

#: The state a law's step is timed at: 5 deg tilt, slight motion (x m, xdot m/s, theta rad,
#: thetadot rad/s).
COST_STATE = np.array([[0.0, 0.1, math.radians(5.0), 0.05]])


def _median_call(fn, calls: int, budget_s: float) -> tuple[float, int]:
    """The median time of ``fn()`` over ``calls`` calls (fewer once they have taken
    ``budget_s`` s) and the calls made."""
    times, spent = [], 0.0
    for _ in range(calls):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
        spent += times[-1]
        if spent > budget_s:
            break
    return statistics.median(times), len(times)


def step_times(ctrl, calls: int, budget_s: float = math.inf) -> dict:
    """``python`` and ``c`` (None without a C twin) median step times, s, and the calls. A
    plug-in (:class:`~twr.arena.plugins.Guarded`) is timed without its guard's checks, which
    the built-in laws do not pay, within ``budget_s`` s of calls."""
    law = ctrl
    if isinstance(ctrl, Guarded):
        ctrl(COST_STATE, 0.0)  # checked once, then timed bare
        law = ctrl.inner
    try:
        python, made = _median_call(lambda: law(COST_STATE, 0.0), calls, budget_s)
    except Exception as exc:  # a plug-in that fails on a later call is its own fault
        if law is ctrl:
            raise
        raise PluginFault(f"{ctrl.label}: raised {first_line(exc)}") from None
    c = None
    if binding.available() and binding.supports(ctrl):
        c = _median_call(lambda: binding.control(ctrl, COST_STATE, 0.0), calls, budget_s)[0]
    return {"python": python, "c": c, "calls": made}
