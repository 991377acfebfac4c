"""The three matchings reach their targets."""

import math

import numpy as np
import pytest

from tolerances import (
    NUMERIC_LINEARISATION,
    POLYNOMIAL_MATCH,
    SAME_FORMULA,
    SETTLING_MATCH_SAMPLES,
    TORQUE_MATCH,
)
from twr import LFBController, preset, simulate
from twr.controllers.lqr import reduced_linearisation
from twr.design import design_lfb, lfb_physical_polynomial, paper_scaling_gains
from twr.design.matching import (
    loop_settling_time,
    match_initial_torque,
    match_polynomial,
    match_settling_time,
)

PARAMS = preset("paper")


@pytest.mark.parametrize("gain_set", ["designed", "paper"])
def test_polynomial_matching_reproduces_the_lfb_polynomial(gain_set):
    tt = math.radians(86)
    gains = design_lfb(PARAMS, tt) if gain_set == "designed" else paper_scaling_gains(PARAMS, tt)
    lfb = LFBController(PARAMS, gains)
    result = match_polynomial(PARAMS, lfb)
    assert result.matched and abs(result.residual) <= POLYNOMIAL_MATCH
    A, B = reduced_linearisation(PARAMS)
    closed = np.real(np.poly(np.linalg.eigvals(A - B @ result.controller.K.reshape(1, 3))))
    target = lfb_physical_polynomial(PARAMS, gains)
    assert np.allclose(closed, target, rtol=POLYNOMIAL_MATCH, atol=0)
    # the LFB loop linearised numerically has the symbolic polynomial too
    assert result.details["lfb_numeric_residual"] < NUMERIC_LINEARISATION


def test_initial_torque_matching_equalises_torque_at_t0():
    lfb = LFBController(PARAMS, design_lfb(PARAMS, math.radians(87)))
    theta0 = math.radians(86)
    result = match_initial_torque(PARAMS, lfb, theta0=theta0)
    assert result.matched
    assert abs(result.residual) <= TORQUE_MATCH * abs(result.target)
    x0 = np.array([0.0, 0.0, theta0, 0.0])
    assert float(result.controller(x0).torque) == pytest.approx(
        float(lfb(x0).torque), rel=TORQUE_MATCH
    )


def test_settling_time_matching_reaches_the_lfb_settling_time():
    """A short, coarse version of C1 (from 40 degrees, where the LFB settles in ~30 s)."""
    lfb = LFBController(PARAMS, design_lfb(PARAMS, math.radians(60)))
    dt, every = 4e-3, 10
    result = match_settling_time(
        PARAMS,
        lfb,
        theta0=math.radians(40),
        t_final=30.0,
        dt=dt,
        record_every=every,
        n_grid=8,
        rounds=3,  # settling times resolve to a step (not a sample): one more refinement
        bounds=(0.1, 100.0),
    )
    assert math.isfinite(result.target)
    assert result.matched
    assert abs(result.residual) <= max(SETTLING_MATCH_SAMPLES * dt * every, 0.01 * result.target)
    # re-simulating the tuned LQR gives the settling time the matching reported
    tr = simulate(
        params=PARAMS,
        controller=result.controller,
        initial_state=[0.0, 0.0, math.radians(40), 0.0],
        t_final=30.0,
        dt=dt,
        record_every=every,
    )
    assert loop_settling_time(tr) == pytest.approx(result.achieved, abs=SAME_FORMULA)
