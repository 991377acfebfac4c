"""A third plant defined here, by the recipe of twr.plants (a :class:`~twr.plants.Plant` with
accelerations only): every library function that takes a plant either works for it or refuses
it with an error naming it. None falls back on the paper's formulas."""

from __future__ import annotations

import functools
import importlib
import inspect
import math
import pkgutil

import numpy as np
import pytest

import twr
from tolerances import (
    EQUIVALENT_FORMULATIONS,
    MEASURABLE_CHANGE,
    RK4_VS_REFERENCE,
    TOY_ENERGY_DRIFT,
)
from twr import design, preset, robot, simulate
from twr.analysis import margins, sos_region
from twr.analysis.region import empirical_roa
from twr.arena.entrants import design_lqr
from twr.controllers import (
    energy_shaping,
    linear_model,
    mpc_linear,
    mpc_nonlinear,
    pid_cascade,
    pole_placement,
    receding_horizon,
    sliding_mode,
)
from twr.controllers.lqr import LQRController, lqr_gain, reduced_linearisation
from twr.design import entrants
from twr.firmware.complementary import estimator_files
from twr.firmware.config import config_header
from twr.firmware.export import export_c
from twr.firmware.kalman import kalman_export
from twr.hardware import contact, estimators
from twr.hardware.instruments import Instruments
from twr.interop import control as interop
from twr.plants import Plant, get_plant, model
from twr.plants.impulse import Push
from twr.plants.slope import on_slope
from twr.sim import slip
from twr.sim.c.binding import rk4_batch, rollout_final
from twr.sim.c.reaction import rk4_step_of
from twr.sim.engines import libtwr

PARAMS = preset("paper")


def _cart_pole(params, theta, thetadot, torque):
    """A point mass M on a massless rod of length l, hinged on a cart of mass m pushed by the
    force T / r (no wheel inertia, no reaction on the body): xddot and thetaddot (m/s^2,
    rad/s^2) of (M + m) xdd + M l (c thdd - s thd^2) = T / r and l thdd + c xdd = g s."""
    M, m, l, r, g = params.M, params.m, params.l, params.r, params.g
    s, c = np.sin(theta), np.cos(theta)
    xdd = (np.asarray(torque) / r - M * c * g * s + M * l * s * thetadot**2) / (M + m - M * c * c)
    return xdd, (g * s - c * xdd) / l


TOY = Plant(name="toy", summary="a cart-pole pushed by T/r", accelerations=_cart_pole)
STATE = np.array([0.1, 0.4, 0.3, -0.2])
K_PAPER = LQRController.lqr(PARAMS).K
FREE = LQRController(PARAMS, [0.0, 0.0, 0.0], name="no torque")  # T = 0 at every state


def _energy(state):
    """Energy of the cart-pole (J): it is conserved when T = 0."""
    M, m, l, g = PARAMS.M, PARAMS.m, PARAMS.l, PARAMS.g
    xd, th, thd = state[..., 1], state[..., 2], state[..., 3]
    kinetic = 0.5 * (M + m) * xd**2 + M * l * np.cos(th) * xd * thd + 0.5 * M * l * l * thd**2
    return kinetic + M * g * l * np.cos(th)


# --- what works for a plant with accelerations only ------------------------------------------


def test_dynamics_and_contact_forces_are_the_toy_plants():
    """The state derivative is the toy's, and the floor's traction from the momentum balance
    is the push T/r (the toy has no wheel inertia), not the paper's."""
    torque = np.array([-3.0, 0.0, 5.0])
    xdd, thdd = _cart_pole(PARAMS, STATE[2], STATE[3], torque)
    d = model.dynamics(PARAMS, np.tile(STATE, (3, 1)), torque, TOY)
    np.testing.assert_array_equal(d[:, 1], xdd)
    np.testing.assert_array_equal(d[:, 3], thdd)
    f_t, _ = contact.contact_forces(PARAMS, STATE, torque, TOY)
    np.testing.assert_allclose(f_t, torque / PARAMS.r, rtol=0, atol=EQUIVALENT_FORMULATIONS)
    paper = model.dynamics(PARAMS, STATE, 5.0)
    assert abs(d[2, 3] - paper[3]) > MEASURABLE_CHANGE


@pytest.mark.parametrize("engine", ["numpy", "auto"])
def test_simulate_integrates_the_toy_plant_and_conserves_its_energy(engine):
    """RK4 and DOP853 agree on the toy, which conserves its own energy when T = 0 (engine
    "auto" picks numpy: libtwr has no model of it)."""
    start = np.array([0.0, 0.4, 0.01, 0.0])  # it falls at about 29/s: its cart is light
    kw = dict(params=PARAMS, controller=FREE, initial_state=start, t_final=0.1, plant=TOY)
    rk4 = simulate(engine=engine, **kw)
    ref = simulate(method="reference", **kw)
    assert rk4.meta["plant"] == "toy" and rk4.status == ref.status == 0
    np.testing.assert_allclose(rk4.state, ref.state, rtol=0, atol=RK4_VS_REFERENCE)
    drift = np.abs(_energy(ref.state) - _energy(start)) / abs(_energy(start))
    assert np.max(drift) < TOY_ENERGY_DRIFT
    paper = simulate(**{**kw, "plant": "paper"})
    assert np.max(np.abs(paper.state - rk4.state)) > MEASURABLE_CHANGE


def test_the_other_functions_that_work_for_the_toy():
    torques = np.array([1.0, -2.0])
    states = np.tile(STATE, (2, 1))
    f_t, f_n = contact.contact_forces(PARAMS, states, torques, TOY)
    xdd, _ = _cart_pole(PARAMS, STATE[2], STATE[3], torques)
    traction = contact.wheel_traction(PARAMS, states, torques, TOY)
    np.testing.assert_array_equal(traction, torques / PARAMS.r - PARAMS.I * xdd / PARAMS.r**2)
    assert contact.accelerations_of(TOY) is _cart_pole
    assert contact.peak_friction_demand(PARAMS, states, torques, TOY) == np.max(np.abs(f_t) / f_n)
    assert contact.min_normal_force_N(PARAMS, states, torques, TOY) == np.min(f_n)
    assert contact.liftoff_index(PARAMS, states, torques, TOY) is None  # F_n > 0 here
    summary = contact.contact_summary(PARAMS, [0.0, 1.0], states, torques, TOY)
    np.testing.assert_array_equal(summary["traction_N"], f_t)
    bound = contact.mu_lower_bound_search(PARAMS, 0.3, TOY)
    assert 0.0 <= bound <= math.tan(0.3) + EQUIVALENT_FORMULATIONS  # held still: F_t/F_n = tan
    nonlinear = interop.plant_system(PARAMS, plant=TOY)
    np.testing.assert_array_equal(
        nonlinear.dynamics(0.0, STATE, [2.0]), model.dynamics(PARAMS, STATE, 2.0, TOY)
    )
    interop.closed_loop(PARAMS, FREE, plant=TOY)
    roa = empirical_roa(PARAMS, FREE, [5.0], [0.0], t_final=0.1, dt=1e-3, plant=TOY)
    assert roa.outcome.shape == (1, 1)
    assert libtwr.usable(FREE, TOY) is False
    assert "'toy'" in libtwr.unsupported(FREE, TOY)
    assert get_plant(TOY) is TOY
    toy_robot = robot.robot_preset("paper").on(TOY)
    assert toy_robot.plant is TOY and robot.Robot(PARAMS, TOY).plant is TOY
    assert not TOY.has("linearise") and not TOY.has("c") and TOY.state_size == 4


# --- what refuses it by name ------------------------------------------------------------------

INSTRUMENTS = Instruments()

REFUSALS = {
    "twr.plants.model.linearise": lambda: model.linearise(PARAMS, TOY),
    "twr.plants.model.normalised_dynamics": lambda: model.normalised_dynamics(
        PARAMS, STATE, 0.1, TOY
    ),
    "twr.plants.model.power": lambda: model.power(PARAMS, STATE, 1.0, TOY),
    "twr.plants.model.holding_torque": lambda: model.holding_torque(PARAMS, 0.3, TOY),
    "twr.hardware.contact.mu_lower_bound": lambda: contact.mu_lower_bound(PARAMS, 0.3, TOY),
    "twr.controllers.lqr.reduced_linearisation": lambda: reduced_linearisation(PARAMS, False, TOY),
    "twr.controllers.lqr.lqr_gain": lambda: lqr_gain(PARAMS, (1, 1, 1), 1.0, False, TOY),
    "twr.controllers.lqr.LQRController.lqr": lambda: LQRController.lqr(PARAMS, plant=TOY),
    "twr.controllers.lqr.LQRController.__init__": lambda: LQRController(
        PARAMS, K_PAPER, plant=TOY
    ).closed_loop_eigenvalues(),
    "twr.analysis.margins.loop_transfer": lambda: margins.loop_transfer(PARAMS, K_PAPER, TOY),
    "twr.analysis.margins.loop_margins": lambda: margins.loop_margins(PARAMS, K_PAPER, TOY),
    "twr.analysis.margins.controller_margins": lambda: margins.controller_margins(
        PARAMS, FREE, TOY
    ),
    "twr.design.default_theta_tilde_deg": lambda: design.default_theta_tilde_deg(TOY),
    "twr.design.lfb_law": lambda: design.lfb_law(TOY),
    "twr.design.lfb_gains": lambda: design.lfb_gains(PARAMS, plant=TOY),
    "twr.hardware.estimators.kalman_design": lambda: estimators.kalman_design(
        PARAMS, 0.01, INSTRUMENTS, 0.1, None, TOY
    ),
    "twr.hardware.estimators.KalmanFilter.start": lambda: estimators.KalmanFilter().start(
        PARAMS, 0.01, INSTRUMENTS, 1, None, TOY
    ),
    "twr.firmware.kalman.kalman_export": lambda: kalman_export(
        PARAMS, 0.01, INSTRUMENTS, None, "twr export-c", "imu", TOY
    ),
    "twr.firmware.complementary.estimator_files": lambda: estimator_files(
        "kalman", PARAMS, 0.01, "twr export-c", instruments=INSTRUMENTS, sensors="imu", plant=TOY
    ),
    "twr.interop.control.linearised_plant": lambda: interop.linearised_plant(PARAMS, plant=TOY),
    "twr.design.lqr_family": lambda: design.lqr_family(PARAMS, plant=TOY),
    "twr.sim.c.reaction.rk4_step_of": lambda: rk4_step_of(TOY, "a test"),
    "twr.analysis.sos_region.closed_loop_polynomials": lambda: sos_region.closed_loop_polynomials(
        PARAMS, K_PAPER, TOY
    ),
    "twr.analysis.sos_region.certify_lqr": lambda: sos_region.certify_lqr(
        PARAMS, LQRController.lqr(PARAMS), plant=TOY
    ),
    "twr.sim.slip.slip_accelerations": lambda: slip.slip_accelerations(
        PARAMS, [0] * 6, 1, 1, 1, TOY
    ),
    "twr.sim.slip.run_slip": lambda: slip.run_slip(
        PARAMS, FREE, plant=TOY, mu=1.0, initial_state=STATE, t_final=0.1
    ),
    "twr.firmware.config.config_header": lambda: config_header(PARAMS, FREE, "x", plant=TOY),
    "twr.sim.c.binding.rk4_batch": lambda: rk4_batch(
        STATE[None],
        1e-3,
        10,
        1,
        params=PARAMS,
        controller=FREE,
        plant=TOY,
        speed_ref=0.0,
        torque_limit=None,
        hold_steps=None,
        fall_angle=1.5,
    ),
    "twr.sim.c.binding.rollout_final": lambda: rollout_final(
        STATE[None], params=PARAMS, controller=FREE, t_final=0.01, plant=TOY
    ),
    "twr.sim.simulate.simulate": lambda: simulate(
        params=PARAMS, controller=FREE, initial_state=STATE, t_final=0.1, plant=TOY, engine="c"
    ),
    "twr.plants.slope.on_slope": lambda: on_slope(TOY, 0.1),
    "twr.sim.loop.LoopSpec.__init__": lambda: simulate(
        params=PARAMS, controller=FREE, initial_state=STATE, t_final=0.1, plant=TOY, push=Push(1.0)
    ),
    "twr.arena.entrants.design_lqr": lambda: design_lqr(PARAMS, TOY),
}


# the arena's entrants: every design rule reads the linearisation
_CASCADE = pid_cascade.design_cascade_gains(PARAMS)
_SLIDING = sliding_mode.design_sliding_gains(PARAMS)
_SHAPING = energy_shaping.design_energy_gains(PARAMS)
_Q, _R = design.lqr_default_weights(PARAMS)
# the design functions (params, plant, ...) of the entrants' rules
REFUSALS.update(
    {
        f"{module.__name__}.{name}": functools.partial(getattr(module, name), PARAMS, TOY)
        for module, name in (
            (linear_model, "upright_model"),
            (pole_placement, "pole_placement_poles"),
            (pole_placement, "design_pole_placement"),
            (pid_cascade, "design_cascade_gains"),
            (pid_cascade, "design_pid_cascade"),
            (sliding_mode, "design_sliding_gains"),
            (sliding_mode, "design_sliding_mode"),
            (energy_shaping, "plant_groups"),
            (energy_shaping, "design_energy_gains"),
            (energy_shaping, "design_energy_shaping"),
        )
    }
)
REFUSALS.update(
    {
        "twr.controllers.pole_placement.placed_gain": lambda: pole_placement.placed_gain(
            PARAMS, [-1, -2, -3, -4], plant=TOY
        ),
        "twr.controllers.pole_placement.PolePlacementController.__init__": (
            lambda: pole_placement.PolePlacementController(
                PARAMS, np.ones(4), [-1, -2, -3, -4], 1.0, include_position=True, plant=TOY
            ).closed_loop_eigenvalues()
        ),
        # the law realises its wheel acceleration through the plant's PFL, which the toy lacks
        "twr.controllers.energy_shaping.EnergyShapingController.__init__": (
            lambda: energy_shaping.EnergyShapingController(PARAMS, _SHAPING, plant=TOY)(STATE)
        ),
        "twr.controllers.mpc_linear.LinearMPCController.__init__": (
            lambda: mpc_linear.LinearMPCController(PARAMS, _Q, _R, plant=TOY)
        ),
        "twr.controllers.mpc_linear.design_linear_mpc": lambda: mpc_linear.design_linear_mpc(
            PARAMS, TOY, q=_Q, r=_R
        ),
        "twr.controllers.mpc_nonlinear.NonlinearMPCController.__init__": (
            lambda: mpc_nonlinear.NonlinearMPCController(PARAMS, _Q, _R, plant=TOY)
        ),
        "twr.controllers.mpc_nonlinear.design_nonlinear_mpc": (
            lambda: mpc_nonlinear.design_nonlinear_mpc(PARAMS, TOY, q=_Q, r=_R)
        ),
        "twr.design.entrants.design_entrant": lambda: entrants.design_entrant(
            "pole-placement", PARAMS, TOY
        ),
    }
)


def test_the_entrants_parts_that_need_accelerations_only_work_for_the_toy():
    # the sliding-mode law's model error is measured on the plant's own accelerations
    g = _SLIDING
    theta, rate = np.array([0.1, -0.2]), np.array([0.3, 0.5])
    f_n, g_n = sliding_mode.surface_rates(PARAMS, TOY, g.c0, g.c1, g.speed_mix, theta, rate)
    xdd0, tdd0 = _cart_pole(PARAMS, theta, rate, 0.0)
    np.testing.assert_allclose(f_n, (1 - g.c0 * g.speed_mix) * tdd0 + g.c0 * xdd0 + g.c1 * rate)
    delta, gamma = sliding_mode.model_error(
        PARAMS, TOY, g.c0, g.c1, g.speed_mix, g.theta_gain, g.b, theta, rate
    )
    np.testing.assert_allclose(gamma, g_n / g.b)
    margin = sliding_mode.reaching_margin(PARAMS, TOY, g, theta, rate)
    np.testing.assert_allclose(margin[..., 0], gamma * g.K - delta)
    # the laws that hold their plant only for reports take it as it is
    for law in (
        pid_cascade.PIDCascadeController(PARAMS, _CASCADE, plant=TOY),
        sliding_mode.SlidingModeController(PARAMS, g, plant=TOY),
    ):
        assert law.plant is TOY and np.isfinite(law(STATE).torque)
    horizon = receding_horizon.RecedingHorizon(
        PARAMS, _Q, _R, plant=TOY, horizon=5, period=0.01, torque_limit=None
    )
    assert horizon.plant is TOY


def _mujoco_robot():
    pytest.importorskip("mujoco")
    from twr.sim.mujoco import MujocoRobot

    MujocoRobot(PARAMS, TOY, 1.0)


REFUSALS["twr.sim.mujoco.MujocoRobot.__init__"] = _mujoco_robot


@pytest.mark.parametrize("name", sorted(REFUSALS))
def test_functions_without_a_formula_for_the_toy_refuse_it_by_name(name):
    with pytest.raises(ValueError, match="'toy'"):
        REFUSALS[name]()


def test_export_refuses_the_toy_before_writing(tmp_path):
    out = tmp_path / "export"
    with pytest.raises(ValueError, match="'toy'"):
        export_c(PARAMS, FREE, out, "twr export-c", plant=TOY)
    assert not out.exists()


#: Functions with a ``plant`` parameter covered by the tests above, or why not here.
COVERED = {
    *REFUSALS,
    "twr.firmware.export.export_c",
    "twr.plants.model.dynamics",
    "twr.sim.simulate.simulate",
    "twr.sim.loop.LoopSpec.__init__",
    "twr.sim.engines.libtwr.usable",
    "twr.sim.engines.libtwr.unsupported",
    "twr.plants.get_plant",
    "twr.robot.Robot.__init__",
    "twr.robot.Robot.on",
    "twr.analysis.region.empirical_roa",
    "twr.controllers.sliding_mode.surface_rates",
    "twr.controllers.sliding_mode.model_error",
    "twr.controllers.sliding_mode.reaching_margin",
    "twr.controllers.pid_cascade.PIDCascadeController.__init__",
    "twr.controllers.sliding_mode.SlidingModeController.__init__",
    "twr.controllers.receding_horizon.RecedingHorizon.__init__",
    "twr.interop.control.plant_system",
    "twr.interop.control.closed_loop",
    *(
        f"twr.hardware.contact.{n}"
        for n in (
            "accelerations_of",
            "contact_forces",
            "wheel_traction",
            "peak_friction_demand",
            "min_normal_force_N",
            "liftoff_index",
            "contact_summary",
            "mu_lower_bound_search",
        )
    ),
}
ELSEWHERE = {
    # the estimators without a model of the robot never read it
    "twr.hardware.estimators.Estimator.start": "a protocol",
    "twr.hardware.estimators.ComplementaryFilter.start": "no plant model",
    "twr.hardware.estimators.start_feedback": "passes it to Estimator.start (KalmanFilter above)",
    # firmware folders: their plant is the libtwr code in twr_config.h, refused at export
    "twr.firmware.sil.FirmwareConfig.__init__": "read from twr_config.h",
    "twr.firmware.sil.sil_simulate": "simulates through twr.simulate (above) on an exported folder",
    "twr.firmware.sil_filters.FirmwareEstimator.start": "an exported folder's filter",
    "twr.firmware.sil_filters.python_twin": "kalman_design (above) for an exported folder",
    "twr.sim.mujoco.run": "builds MujocoRobot (above)",
    # the Gymnasium environments take the paper's plant by name only
    "twr.interop.gym.config.BalanceConfig.__init__": "make_config checks it",
    "twr.interop.gym.config.make_config": "plant must be 'paper'",
    "twr.experiments.friction.bound_largest_start": "mu_lower_bound (above)",
    "twr.analysis.sos_region.SosCertificate.__init__": "the record certify_lqr (above) returns",
    "twr.interop.sweep.spec.SweepSpec.__init__": "a plant of PLANT_NAMES, checked when read",
    # the arena's LFB entrants are one law each, designed on its own equations whatever the
    # plant it runs on; its runs go through twr.simulate and run_slip (above)
    "twr.arena.entrants.design_lfb_paper": "the paper's law on the paper's equations",
    "twr.arena.entrants.design_lfb_reaction_law": "the reaction law on the reaction equations",
    "twr.arena.plugins.build_plugin": "hands the plant to the user's class",
    "twr.arena.runs.Setup.__init__": "a record; its runs go through simulate (above)",
}


def _functions_taking_a_plant():
    found = set()
    for info in pkgutil.walk_packages(twr.__path__, "twr."):
        if info.name.startswith("twr.cli") or info.name.endswith("__main__"):
            continue
        try:
            module = importlib.import_module(info.name)
        except ImportError:  # an optional extra that is not installed
            continue
        for name, obj in vars(module).items():
            if getattr(obj, "__module__", None) != module.__name__ or name.startswith("_"):
                continue
            members = [(name, obj)] if inspect.isfunction(obj) else []
            if inspect.isclass(obj):
                members = [
                    (f"{name}.{n}", getattr(f, "__func__", f))
                    for n, f in vars(obj).items()
                    if inspect.isfunction(getattr(f, "__func__", f))
                    and (n == "__init__" or not n.startswith("_"))
                ]
            for qualname, f in members:
                if "plant" in inspect.signature(f).parameters:
                    found.add(f"{module.__name__}.{qualname}")
    return found


def test_every_function_taking_a_plant_is_checked_on_the_toy():
    found = _functions_taking_a_plant()
    assert found - COVERED - set(ELSEWHERE) == set()
    assert len(found) > 40  # the walk did find the library
