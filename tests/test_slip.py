"""The Coulomb slip model: identical to the no-slip model when the friction suffices, an energy
balance with dissipating friction when it does not, and the encoder-speed option."""

import math

import numpy as np
import pytest
from scipy.integrate import cumulative_trapezoid, solve_ivp

from tolerances import SLIP_ENERGY, SLIP_VS_NO_SLIP
from twr import LQRController, preset
from twr.controllers import lfb_reaction as L
from twr.plants import model
from twr.plants.model import THETA, XDOT
from twr.sim import slip as S

PARAMS = preset("paper")
START = [0.0, 0.0, math.radians(20.0), 0.0]


def test_with_enough_friction_it_is_the_no_slip_model():
    ctrl = L.LFBReactionController(PARAMS, L.design_lfb_reaction(PARAMS, math.radians(89.0)))
    run = S.run_slip(PARAMS, ctrl, plant="reaction", mu=10.0, initial_state=START, t_final=1.0)
    assert run.status == "completed" and run.summary["slip_time_s"] == 0.0
    ref = solve_ivp(
        lambda t, x: model.dynamics(PARAMS, x, float(ctrl(x).torque), "reaction"),
        (0.0, 1.0),
        START,
        method="DOP853",
        rtol=1e-10,
        atol=1e-12,
        t_eval=run.t,
    )
    np.testing.assert_allclose(run.state[:, :4], ref.y.T, atol=SLIP_VS_NO_SLIP)
    assert run.summary["max_slip_m"] < SLIP_VS_NO_SLIP


@pytest.mark.parametrize("plant", ["reaction", "paper"])
def test_energy_balance_while_slipping_and_friction_dissipates(plant):
    """E(t) - E(0) = integral of the motor's power and of the friction's power F_t v_s <= 0,
    with the wheels' spin energy 1/2 I phidot^2 counted on its own."""
    ctrl = LQRController.lqr(PARAMS, plant=plant)
    run = S.run_slip(PARAMS, ctrl, plant=plant, mu=0.2, initial_state=START, t_final=1.0)
    assert run.summary["slip_time_s"] > 0.05 and run.summary["max_slip_m"] > 0.1
    y = run.state
    v_s = y[:, XDOT] - PARAMS.r * y[:, S.PHIDOT]
    rel_rate = y[:, S.PHIDOT] - (y[:, 3] if plant == "reaction" else 0.0)
    friction_power = run.traction_N * v_s
    power = run.torque * rel_rate + friction_power
    energy = S.energy_with_spin(PARAMS, y)
    residual = energy - energy[0] - cumulative_trapezoid(power, run.t, initial=0.0)
    assert np.max(np.abs(residual)) < SLIP_ENERGY * np.max(np.abs(energy - energy[0]))
    assert np.max(friction_power) <= SLIP_VS_NO_SLIP * PARAMS.M * PARAMS.g
    assert np.min(friction_power) < -1.0  # it does dissipate
    assert run.summary["peak_friction_demand"] == pytest.approx(0.2, rel=1e-12)


@pytest.mark.parametrize("plant", ["reaction", "paper"])
def test_the_summary_is_taken_at_every_integration_step_not_from_the_samples(plant):
    """The slip, friction demand and slip time do not depend on the sampling interval (the
    integrator takes the same steps: t_eval only reads its dense output), and the slip time
    is the slipping phases' length, not a sum over samples."""
    ctrl = LQRController.lqr(PARAMS, plant=plant)
    run = dict(plant=plant, mu=0.2, initial_state=START, t_final=1.0)
    fine = S.run_slip(PARAMS, ctrl, **run, sample_dt=1e-3)
    coarse = S.run_slip(PARAMS, ctrl, **run, sample_dt=0.1)
    assert len(coarse.t) < len(fine.t) / 50
    for key in ("max_slip_m", "peak_friction_demand", "slip_time_s"):
        assert coarse.summary[key] == fine.summary[key], key
    # the samples' count of it is off by at most a sampling interval per switch
    slipping = ~fine.sticking[:-1]
    switches = int(np.sum(np.diff(fine.sticking.astype(int)) != 0))
    by_samples = float(np.sum(np.diff(fine.t)[slipping]))
    assert fine.summary["slip_time_s"] > 0.05
    assert abs(fine.summary["slip_time_s"] - by_samples) <= 1e-3 * (switches + 1)


def test_reaction_lqr_recovers_past_the_bound_but_the_paper_plant_falls():
    """At 20 deg the reaction plant needs mu >= 0.16 and the paper plant mu >= tan 20 = 0.36;
    with mu = 0.2 the reaction plant's LQR slips 28 cm and recovers, the paper's falls."""
    ours = S.run_slip(
        PARAMS,
        LQRController.lqr(PARAMS, plant="reaction"),
        plant="reaction",
        mu=0.2,
        initial_state=START,
        t_final=1.5,
    )
    paper = S.run_slip(
        PARAMS, LQRController.lqr(PARAMS), plant="paper", mu=0.2, initial_state=START, t_final=1.5
    )
    assert ours.summary["recovered"] and paper.status == "fell"


def test_encoder_speed_feedback_differs_only_while_slipping():
    ctrl = LQRController.lqr(PARAMS, plant="reaction")
    kwargs = dict(plant="reaction", initial_state=START, t_final=0.5)
    for mu, differs in ((10.0, False), (0.2, True)):
        true = S.run_slip(PARAMS, ctrl, mu=mu, **kwargs)
        enc = S.run_slip(PARAMS, ctrl, mu=mu, speed_from="encoder", **kwargs)
        gap = np.max(np.abs(true.state[:, THETA] - np.interp(true.t, enc.t, enc.state[:, THETA])))
        assert (gap > 1e-3) == differs


def test_bad_options_are_one_line_errors():
    ctrl = LQRController.lqr(PARAMS, plant="reaction")
    with pytest.raises(ValueError, match="plant must be one of"):
        S.run_slip(PARAMS, ctrl, plant="x", mu=1.0, initial_state=START, t_final=0.1)
    with pytest.raises(ValueError, match=r"mu .* must be a finite number in \(0, 100\]"):
        S.run_slip(PARAMS, ctrl, plant="paper", mu=0.0, initial_state=START, t_final=0.1)
    with pytest.raises(ValueError, match="speed_from"):
        S.run_slip(
            PARAMS, ctrl, plant="paper", mu=1.0, initial_state=START, t_final=0.1, speed_from="gps"
        )
