"""A status means the same on every engine (numpy RK4, C RK4, the DOP853 reference): a
non-finite state or torque is NONFINITE, whichever law and whichever RK4 stage met it; only
the LFB's guard is SINGULAR; a run that ends at its start ends at t = 0 with the start as its
first sample."""

from __future__ import annotations

import math

import numpy as np
import pytest

import twr
from twr.design import design_lfb
from twr.sim.c import binding as cengine
from twr.sim.loop import SimStatus

P = twr.preset("paper")
LQR = twr.LQRController.lqr(P)
LFB = twr.LFBController(P, design_lfb(P, math.radians(70)))
ENGINES = [dict(engine="numpy"), dict(engine="c"), dict(method="reference")]

# (controller, start, status, end time s): the blow-up start is finite, its first RK4 stage
# is not (a pitch rate of 1e200 rad/s squares to inf)
CASES = [
    (LQR, [0.0, 0.0, 0.1, 1e200], SimStatus.NONFINITE, 0.0),
    (LFB, [0.0, 0.0, 0.1, 1e200], SimStatus.NONFINITE, 0.0),
    (LQR, [math.nan, 0.0, 0.0, 0.0], SimStatus.NONFINITE, 0.0),
    (LFB, [math.nan, 0.0, 0.0, 0.0], SimStatus.NONFINITE, 0.0),
    (LFB, [0.0, 0.0, LFB.theta_tilde, 0.0], SimStatus.SINGULAR, 0.0),
    (LQR, [0.0, 0.0, 1.7, 0.0], SimStatus.FELL, None),
]


@pytest.mark.parametrize(("ctrl", "x0", "status", "end"), CASES)
def test_every_engine_reports_the_same_status(ctrl, x0, status, end):
    runs = [
        twr.simulate(params=P, controller=ctrl, initial_state=x0, t_final=0.5, **kw)
        for kw in ENGINES
    ]
    assert [SimStatus(int(r.status)) for r in runs] == [status] * len(ENGINES)
    if end is not None:
        assert [float(r.end_time) for r in runs] == [end] * len(ENGINES)
        for r in runs:  # the first sample is the start, NaN where the start is NaN
            np.testing.assert_array_equal(r.state[0], np.asarray(x0, dtype=float))


@pytest.mark.parametrize("ctrl", [LQR, LFB], ids=["lqr", "lfb"])
def test_a_non_finite_stage_of_a_batch_lane_is_non_finite_in_every_kernel(ctrl):
    """The C engine's SIMD lanes (exact and fast kernel) and its scalar path agree with
    numpy: the blown-up member is NONFINITE, the one crossing the LFB's guard SINGULAR."""
    x0 = np.array([[0.0, 0.0, 0.1, 1e200], [0.0, 0.0, 0.1, 0.0], [0, 0, 1.22, 0.5]] * 4)
    want = twr.simulate(params=P, controller=ctrl, initial_state=x0, t_final=0.5, engine="numpy")
    assert want.status[0] == SimStatus.NONFINITE
    for kernel, scalar in (("exact", False), ("exact", True), ("fast", False)):
        got = cengine.rk4_batch(
            x0, 1e-3, 500, 1, params=P, controller=ctrl, speed_ref=0.0, torque_limit=None,
            hold_steps=None, fall_angle=math.pi / 2, kernel=kernel, scalar=scalar,
        )  # fmt: skip
        assert got[4].tolist() == want.status.tolist(), (kernel, scalar)
        assert got[5].tolist() == want.end_time.tolist(), (kernel, scalar)
