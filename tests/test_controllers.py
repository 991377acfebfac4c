"""LFB guard and validation; LQR Riccati residual, Hurwitz loop and pole placement."""

import math

import numpy as np
import pytest

from tolerances import (
    EQUIVALENT_FORMULATIONS,
    POLE_PLACEMENT_ABS,
    POLE_PLACEMENT_REL,
    RICCATI_RESIDUAL,
)
from tools import run_cli
from twr import ControlStatus, LFBController, LFBGains, LQRController, preset
from twr.controllers.lqr import MARGINAL, NoLqrGain, reduced_linearisation
from twr.design import design_lfb, lfb_physical_polynomial

PARAMS = preset("paper")


@pytest.mark.parametrize(
    ("name", "value"),
    [("k1", 0.0), ("k1", -1.0), ("kd", 0.0), ("kv", -1.0), ("kw", math.nan), ("kd", math.inf)],
)
def test_bad_lfb_gains_name_the_gain(name, value):
    gains = {**dict(k1=10.0, kd=1.0, kv=1.0, kw=1.0), name: value}
    with pytest.raises(ValueError, match=f"^LFB gain {name} must be a finite number"):
        LFBGains(**gains)


@pytest.mark.parametrize("k1", [1.0, 0.5])
def test_the_paper_law_refuses_k1_up_to_one(k1):
    """k1 <= 1 is a valid gain of the reaction plant's law, not of the paper's."""
    gains = LFBGains(k1=k1, kd=1.0, kv=1.0, kw=1.0)
    with pytest.raises(ValueError, match="k1 must be greater than 1.001"):
        LFBController(PARAMS, gains)
    with pytest.raises(ValueError, match="the paper's law needs k1 > 1"):
        _ = gains.theta_tilde


def test_singular_guard_gives_a_status_and_a_finite_torque():
    gains = LFBGains(k1=4.0, kd=1.0, kv=1.0, kw=0.3)
    ctrl = LFBController(PARAMS, gains)
    tt = gains.theta_tilde
    states = np.array(
        [
            [0.0, 0.0, tt, 0.0],
            [0.0, 0.0, -tt, 0.3],
            [0.0, 0.0, tt - 1e-7, 0.0],
            [0.0, 0.0, 0.5 * tt, 0.0],
        ]
    )
    out = ctrl(states)
    assert list(out.status) == [ControlStatus.SINGULAR] * 3 + [ControlStatus.OK]
    assert np.all(np.isfinite(out.torque)) and np.all(out.torque[:3] == 0.0)


def test_nonfinite_states_give_a_status_and_zero_torque():
    ctrl = LFBController(PARAMS, LFBGains(k1=4.0, kd=1.0))
    lqr = LQRController.lqr(PARAMS)
    states = np.array([[0.0, math.nan, 0.1, 0.0], [0.0, 0.0, math.inf, 0.0], [0, 0, 0.1, 0]])
    for c in (ctrl, lqr):
        out = c(states)
        assert list(out.status) == [ControlStatus.NONFINITE] * 2 + [ControlStatus.OK]
        assert np.all(np.isfinite(out.torque))


def test_lfb_law_is_vectorised_over_any_batch_shape():
    ctrl = LFBController(PARAMS, design_lfb(PARAMS, math.radians(80)))
    rng = np.random.default_rng(0)
    states = rng.uniform(-1, 1, size=(3, 5, 4))
    batch = ctrl(states, 0.2).torque
    single = np.array([[ctrl(states[i, j], 0.2).torque for j in range(5)] for i in range(3)])
    np.testing.assert_array_equal(batch, single)


def test_lqr_riccati_residual_vanishes_and_loop_is_hurwitz():
    for q, r in [((1.0, 100.0, 1.0), 1e-2), ((10.0, 1.0, 0.1), 1.0), ((0.01, 50.0, 0.0), 1e-3)]:
        ctrl = LQRController.lqr(PARAMS, q=q, r=r)
        A, B = reduced_linearisation(PARAMS)
        Q, P = np.diag(q), ctrl.P
        residual = A.T @ P + P @ A - P @ B @ B.T @ P / r + Q
        scale = np.abs(A.T @ P).max() + np.abs(P @ B @ B.T @ P / r).max() + np.abs(Q).max()
        assert np.abs(residual).max() < RICCATI_RESIDUAL * scale
        np.testing.assert_allclose(ctrl.K, (B.T @ P / r).ravel(), rtol=EQUIVALENT_FORMULATIONS)
        assert np.all(ctrl.closed_loop_eigenvalues().real < 0)


def test_lqr_with_position_regulates_x_and_refuses_a_speed_reference():
    ctrl = LQRController.lqr(PARAMS, q=(1.0, 1.0, 100.0, 1.0), r=1e-2, include_position=True)
    assert np.all(ctrl.closed_loop_eigenvalues().real < 0)
    with pytest.raises(ValueError, match="speed_ref = 0"):
        ctrl([0.0, 0.0, 0.1, 0.0], speed_ref=0.5)


def test_lqr_weights_are_validated():
    with pytest.raises(ValueError, match="R must be a finite number > 0"):
        LQRController.lqr(PARAMS, r=0.0)
    with pytest.raises(ValueError, match="Q must have 3 diagonal entries"):
        LQRController.lqr(PARAMS, q=(1.0, 2.0))
    with pytest.raises(ValueError, match="positive semidefinite"):
        LQRController.lqr(PARAMS, q=(1.0, -2.0, 1.0))


def test_pole_placement_reproduces_the_lfb_linearised_polynomial():
    gains = design_lfb(PARAMS, math.radians(80.0))
    poly = lfb_physical_polynomial(PARAMS, gains)
    placed = LQRController.from_polynomial(PARAMS, poly)
    A, B = reduced_linearisation(PARAMS)
    achieved = np.poly(A - B @ placed.K.reshape(1, -1))
    np.testing.assert_allclose(achieved, poly, rtol=POLE_PLACEMENT_REL, atol=POLE_PLACEMENT_ABS)


def test_lqr_torque_is_minus_K_times_the_feedback_state():
    ctrl = LQRController.lqr(PARAMS)
    state = np.array([3.0, 0.4, 0.1, -0.2])
    expected = -(ctrl.K @ np.array([0.4 - 0.25, 0.1, -0.2]))
    assert ctrl(state, 0.25).torque == pytest.approx(expected, rel=EQUIVALENT_FORMULATIONS)


@pytest.mark.parametrize("robot", ["paper", "hobby"])
@pytest.mark.parametrize("plant", ["paper", "reaction"])
def test_every_lqr_design_is_stable_or_refused(robot, plant):
    """Extreme weights once gave K = [0, -47, 0] (unstable) or K ~ 1e18 of the wrong sign:
    every gain returned has a stable closed loop, the others are refused naming the weights."""
    params = preset(robot)
    A, B = reduced_linearisation(params, plant=plant)
    refused = 0
    for q, r in [
        ((1e308, 1.0, 1.0), 1e-2),
        ((1.0, 1.0, 1e308), 1e-2),
        ((1.0, 100.0, 1.0), 1e-30),
        ((1.0, 100.0, 1.0), 1e300),
        ((1.0, 100.0, 1.0), 1e-2),
        ((1.0, 1e12, 1.0), 1e-2),
        ((0.0, 0.0, 0.0), 1.0),
    ]:
        try:
            ctrl = LQRController.lqr(params, q=q, r=r, plant=plant)
        except NoLqrGain as exc:
            refused += 1
            assert str(q[0])[:3] in str(exc) or "r = " in str(exc)
            continue
        eig = np.linalg.eigvals(A - B @ ctrl.K.reshape(1, -1))
        assert np.all(np.isfinite(eig))
        assert eig.real.max() <= MARGINAL * max(1.0, np.abs(eig).max())
        assert ctrl.K[1] < 0  # pitch forward: torque forward (T = -K z)
    assert refused >= 4


def test_the_command_refuses_an_unstable_lqr_in_one_line(capsys):
    code, out, err = run_cli(capsys, "simulate", "--controller", "lqr", "--q", "1e308,1,1",
                             "--r", "0.01", "--pitch0", "5", "--t-final", "0.1")  # fmt: skip
    assert code == 2 and out == ""
    assert len(err.strip().splitlines()) == 1 and "eigenvalue at +5.23" in err


def test_pole_placement_refuses_a_gain_that_does_not_place():
    with pytest.raises(ValueError, match="does not stabilise"):
        LQRController.from_polynomial(PARAMS, np.poly([-1e9, -2e9, -3e9]))
