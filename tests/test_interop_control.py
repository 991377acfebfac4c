"""twr as python-control systems: the closed loop simulated by python-control equals
twr.simulate, its linearisation has the design's polynomial, and python-control's lqr,
stability_margins and bode_plot work on what twr returns."""

import math

import control
import numpy as np
import pytest

import twr
from tolerances import (
    FORWARD_DIFFERENCE,
    INTEROP_VS_REFERENCE,
    RICCATI_RESIDUAL,
    RK4_VS_REFERENCE,
)
from twr.design import design_lfb, lfb_physical_polynomial
from twr.interop.control import (
    SIGNAL_UNITS,
    closed_loop,
    controller_system,
    linearised_plant,
    lqr_loop_transfer,
    plant_system,
)
from twr.plants.model import STATE_NAMES, linearise

PAPER = twr.preset("paper")
LFB = twr.LFBController(PAPER, design_lfb(PAPER, math.radians(60)))
LQR = twr.LQRController.lqr(PAPER, q=(1.0, 1e4, 1.0), r=1e-2)
SOLVER = dict(solve_ivp_method="DOP853", solve_ivp_kwargs=dict(rtol=1e-10, atol=1e-12))


def _response(ctrl, x0, t_final, speed_ref, torque_limit=None):
    T = np.linspace(0.0, t_final, int(round(t_final / 0.01)) + 1)
    loop = closed_loop(PAPER, ctrl, torque_limit=torque_limit)
    return control.input_output_response(loop, T, U=np.full_like(T, speed_ref), X0=x0, **SOLVER)


def test_signals_are_named_with_units():
    loop = closed_loop(PAPER, LFB)
    assert loop.input_labels == ["xdot_ref"]
    assert loop.output_labels == [*STATE_NAMES, "T"]
    assert plant_system(PAPER).input_labels == ["T"]
    assert controller_system(LQR).output_labels == ["T"]
    assert set(loop.input_labels + loop.output_labels) <= set(SIGNAL_UNITS)
    assert SIGNAL_UNITS["theta"] == "rad" and SIGNAL_UNITS["T"] == "N m"


@pytest.mark.parametrize("ctrl", [LFB, LQR], ids=["lfb", "lqr"])
def test_input_output_response_equals_twr_simulate(ctrl):
    x0 = [0.0, 0.0, math.radians(20.0), 0.1]
    ref = 0.5
    resp = _response(ctrl, x0, 3.0, ref)
    sim = dict(params=PAPER, controller=ctrl, initial_state=x0, t_final=3.0, speed_ref=ref)
    reference = twr.simulate(**sim, dt=0.01, method="reference")
    np.testing.assert_allclose(resp.time, reference.t, rtol=0, atol=1e-12)
    np.testing.assert_allclose(resp.states.T, reference.state, rtol=0, atol=INTEROP_VS_REFERENCE)
    scale = np.max(np.abs(reference.torque))
    np.testing.assert_allclose(
        resp.outputs[4], reference.torque, rtol=0, atol=INTEROP_VS_REFERENCE * scale
    )
    rk4 = twr.simulate(**sim, dt=1e-3, record_every=10)
    np.testing.assert_allclose(resp.states.T, rk4.state, rtol=0, atol=RK4_VS_REFERENCE)


def test_torque_limit_of_the_controller_system_matches_simulate():
    x0 = [0.0, 0.0, math.radians(30.0), 0.0]
    resp = _response(LFB, x0, 2.0, 0.0, torque_limit=65.0)
    ref = twr.simulate(
        params=PAPER,
        controller=LFB,
        initial_state=x0,
        t_final=2.0,
        dt=0.01,
        torque_limit=65.0,
        method="reference",
    )
    assert np.max(np.abs(resp.outputs[4])) == pytest.approx(65.0)
    np.testing.assert_allclose(resp.states.T, ref.state, rtol=0, atol=INTEROP_VS_REFERENCE)


def test_linearised_closed_loop_has_the_designed_polynomial():
    lin = control.linearize(closed_loop(PAPER, LFB), np.zeros(4), [0.0])
    # x is not fed back: one pole at 0 besides the design's three
    expected = np.polymul(lfb_physical_polynomial(PAPER, LFB.gains), [1.0, 0.0])
    got = np.poly(lin.A)
    np.testing.assert_allclose(got, expected, rtol=FORWARD_DIFFERENCE, atol=FORWARD_DIFFERENCE)


def test_linearised_plant_is_the_jacobian_of_the_plant_system():
    A, B = linearise(PAPER)
    ss = linearised_plant(PAPER)
    assert isinstance(ss, control.StateSpace)
    assert ss.state_labels == list(STATE_NAMES) and ss.input_labels == ["T"]
    np.testing.assert_array_equal(ss.A, A)
    numeric = control.linearize(plant_system(PAPER), np.zeros(4), [0.0])
    np.testing.assert_allclose(numeric.A, A, rtol=FORWARD_DIFFERENCE, atol=FORWARD_DIFFERENCE)
    np.testing.assert_allclose(numeric.B, B, rtol=FORWARD_DIFFERENCE, atol=1e-9)


def test_control_lqr_on_the_statespace_gives_twr_lqr_gain():
    q, r = (1.0, 1.0, 1e4, 1.0), 1e-2
    K, P, _ = control.lqr(linearised_plant(PAPER), np.diag(q), r)
    ours = twr.LQRController.lqr(PAPER, q=q, r=r, include_position=True)
    np.testing.assert_allclose(np.ravel(K), ours.K, rtol=RICCATI_RESIDUAL)
    # P solves the Riccati equation of the StateSpace's matrices
    A, B = linearise(PAPER)
    residual = A.T @ P + P @ A - P @ B @ B.T @ P / r + np.diag(q)
    assert np.max(np.abs(residual)) < RICCATI_RESIDUAL * np.max(np.abs(P @ A))


def test_lqr_loop_has_the_guaranteed_phase_margin():
    # Kalman's inequality |1 + L(jw)| >= 1 of a single-input LQR: phase margin >= 60 degrees
    loop = lqr_loop_transfer(PAPER, LQR.K)
    gm, pm, _sm, _wg, wc, _ws = control.stability_margins(loop)
    assert pm >= 60.0
    assert np.all(np.abs(1.0 + loop(1j * np.logspace(-2, 3, 400)).ravel()) >= 1.0 - 1e-9)
    assert wc > 0


def test_bode_plot_draws_the_loop_transfer():
    loop = lqr_loop_transfer(PAPER, LQR.K)
    omega = np.logspace(-1, 2, 50)
    plot = control.bode_plot(loop, omega)
    magnitude_line = plot.lines[0, 0][0]
    np.testing.assert_allclose(magnitude_line.get_xdata(), omega)
    expected = np.abs(loop(1j * omega)).ravel()
    np.testing.assert_allclose(magnitude_line.get_ydata(), expected, rtol=1e-12)
    import matplotlib.pyplot as plt

    plt.close(plot.figure)


def test_the_reaction_plant_as_a_system_equals_twr_simulate_on_it():
    from twr.controllers.lfb_reaction import LFBReactionController
    from twr.design import lfb_gains

    ctrl = LFBReactionController(PAPER, lfb_gains(PAPER, "designed", None, "reaction"))
    x0 = [0.0, 0.0, math.radians(30.0), 0.0]
    T = np.linspace(0.0, 2.0, 201)
    loop = closed_loop(PAPER, ctrl, plant="reaction")
    resp = control.input_output_response(loop, T, U=np.zeros_like(T), X0=x0, **SOLVER)
    reference = twr.simulate(
        params=PAPER, controller=ctrl, initial_state=x0, t_final=2.0, dt=0.01,
        plant="reaction", method="reference",
    )  # fmt: skip
    np.testing.assert_allclose(resp.states.T, reference.state, rtol=0, atol=INTEROP_VS_REFERENCE)
    A, B = linearise(PAPER, plant="reaction")
    lin = linearised_plant(PAPER, plant="reaction")
    np.testing.assert_array_equal(lin.A, A)
    np.testing.assert_array_equal(lin.B, np.asarray(B).reshape(-1, 1))
    with pytest.raises(ValueError, match="plant"):
        plant_system(PAPER, plant="moon")
