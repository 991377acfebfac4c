"""The registry of the public API that takes numbers: a valid call of each public callable
(:mod:`public_api` says what public means) that takes numbers, arrays, robot parameters or
loop specs, from which ``tests/test_bad_input_registry.py`` derives its bad calls
(:mod:`api_probes`). Callables that take none are in :mod:`api_exclusions` with the reason.

To add a callable: one ``valid(callable, name=value, ...)`` below with arguments that work,
small (a tenth of a second of simulated time, a few states); ``accepts={"arg": "zero huge"}``
where a probe kind is in the argument's range, ``data=("state",)`` for values of a state or
series (any real number there, NaN propagating as in numpy), ``nan_result="why"`` where a NaN
in the answer means something (a time that was never reached)."""

from __future__ import annotations

import math
import tempfile
from pathlib import Path

import numpy as np

import twr
from api_probes import valid
from public_api import callable_name
from twr import design
from twr.analysis import margins, metrics, motor_limits, region, sos, sos_region
from twr.controllers import lfb, lfb_reaction, lqr
from twr.design import matching, pareto, settling_search
from twr.figures import animation, compare, drawing, plotting, region_plot
from twr.firmware import complementary, config, export, kalman, sil_process
from twr.hardware import contact, contact_turning, estimators, instruments, motor, sensing
from twr.interop import control as control_interop
from twr.interop.gym import config as gym_config
from twr.interop.gym import core as gym_core
from twr.interop.gym import env as gym_env
from twr.interop.sweep import compute as sweep_compute
from twr.interop.sweep import run as sweep_run
from twr.interop.sweep import spec as sweep_spec
from twr.plants import model, paper, reaction, turning
from twr.report import web_link
from twr.robot import Robot
from twr.sim import batching, loop, mujoco, slip, trajectory
from twr.sim import simulate as simulate_module
from twr.sim.c import binding, checks
from twr.sim.c import reaction as c_reaction
from twr.util.progress import Progress
from twr.util.webserver import make_server

__all__ = ["REGISTRY"]

P = twr.preset("paper")
HOBBY = twr.preset("hobby")
LQR = twr.LQRController.lqr(P)
GAINS = design.design_lfb(P, math.radians(70))
LFB = twr.LFBController(P, GAINS)
K1 = GAINS.k1
A = P.a
REACTION_GAINS = lfb_reaction.design_lfb_reaction(P, math.radians(80))
REACTION_LFB = lfb_reaction.LFBReactionController(P, REACTION_GAINS)
STATE = [0.0, 0.0, 0.1, 0.0]
STATES = np.array([[0.0, 0.0, 0.1, 0.0], [0.0, 0.1, -0.05, 0.2]])
TRAJ = twr.simulate(params=P, controller=LQR, initial_state=STATE, t_final=0.1, dt=0.002)
BATCH = twr.simulate(params=P, controller=LQR, initial_state=STATES, t_final=0.1, dt=0.002)
SERIES_T = np.linspace(0.0, 1.0, 11)
SERIES_Y = np.exp(-5.0 * SERIES_T)
MOTOR = motor.MOTOR_PRESETS["pololu_37d_30"]
SENSORS = instruments.INSTRUMENT_PRESETS["mpu6050"]
TURN_STATE = [0.0, 0.1, 0.05, 0.0, 0.0, 0.2]
#: Time series of a state and torque of the planar plant, and of the turning plant.
STATE_SERIES = TRAJ.state
TORQUE_SERIES = TRAJ.torque
TURN_SERIES = np.array([TURN_STATE, TURN_STATE])

SPEC = twr.LoopSpec(params=P, controller=LQR, t_final=0.05, dt=0.001)
SAMPLED_SPEC = twr.LoopSpec(
    params=P, controller=LQR, t_final=0.05, dt=0.001, control_period=0.005,
    instruments=SENSORS, estimator=estimators.KalmanFilter(),
)  # fmt: skip
SWEEP = sweep_spec.parse_spec(
    "[sweep]\nt_final_s = 0.05\ndt_s = 0.001\n[grid]\ntheta_tilde_deg = [60.0]\n"
    "pitch0_deg = [5.0]\n"
)
GYM = gym_config.make_config()
FIRMWARE_CONSTANTS = {"radius": P.r, "period": 0.005, "height": 0.1}
STATE6 = [0.0, 0.0, 0.1, 0.0, 0.0, 0.0]


def engine_states(result):
    """The states of an engine's result for the members it reports as sound."""
    return result.states[result.status != twr.SimStatus.NONFINITE]


def fresh_folder() -> Path:
    """A new empty folder for a call that writes one."""
    return Path(tempfile.mkdtemp(prefix="twr-registry-")) / "out"


def closed(server):
    """Close a server a call opened, and answer nothing more of it."""
    server.server_close()


def reported_states(traj):
    """The states of the members a trajectory reports as sound (a NaN in a member whose status
    says NONFINITE is reported, not silent)."""
    sound = np.atleast_1d(traj.status) != twr.SimStatus.NONFINITE
    return traj.state[sound] if traj.state.ndim == 3 else traj.state[: int(sound[0]) * len(traj.t)]


#: The pure functions of the laws: any k1, a > 0 (a huge one too); their reference qp_ref is
#: a value of the states (a number or one per state), probed as data.
LAW = {"k1": "huge", "a": "huge"}
#: Gains, time constants and other numbers > 0 with no upper bound: a huge one is in range.
HUGE = "huge"
#: Why the C laws and rollouts may answer NaN: libtwr reports a state or law that overflows
#: as NONFINITE in its status (a NaN state is allowed in, and comes back flagged).
NONFINITE = "NaN where the status says NONFINITE"

_ENTRIES = [
    # twr.params, twr.sim.loop, twr.sim.simulate: the top level
    valid(twr.RobotParams, **P.to_dict()),
    valid(twr.LoopSpec, params=P, controller=LQR, t_final=0.05,
          accepts={"speed_ref": "zero negative huge", "fall_angle": "huge", "atol": "zero",
                   "slope": "zero"}),
    valid(twr.simulate, params=P, controller=LQR, initial_state=STATE, t_final=0.05,
          accepts={"speed_ref": "zero negative huge", "fall_angle": "huge", "atol": "zero",
                   "slope": "zero"},
          data=("initial_state",), then=reported_states),
    # twr.controllers
    valid(lfb.LFBGains, k1=GAINS.k1, kd=GAINS.kd, kv=GAINS.kv, kw=GAINS.kw,
          accepts=dict.fromkeys(("k1", "kd", "kv", "kw"), HUGE)),
    valid(lfb.LFBController, params=P, gains=GAINS),
    valid(LFB.in_region, state=STATE, accepts={"speed_ref": "zero negative huge"}, data=("state",)),
    valid(lfb.V0, theta=0.1, thetap=0.0, k1=K1, a=A, data=("theta", "thetap"), accepts=LAW),
    valid(lfb.V1, qp=0.0, theta=0.1, thetap=0.0, gains=GAINS, a=A,
          data=("qp", "theta", "thetap", "qp_ref"), accepts=LAW),
    valid(lfb.W, qp=0.0, theta=0.1, thetap=0.0, k1=K1, a=A,
          data=("qp", "theta", "thetap", "qp_ref"), accepts=LAW),
    valid(lfb.Z, qp=0.0, theta=0.1, thetap=0.0, gains=GAINS, a=A,
          data=("qp", "theta", "thetap", "qp_ref"), accepts=LAW),
    valid(lfb.beta, theta=0.1, thetap=0.0, a=A, data=("theta", "thetap"), accepts=LAW),
    valid(lfb.gamma, theta=0.1, k1=K1, a=A, data=("theta",), accepts=LAW),
    valid(lfb.law_v, qp=0.0, theta=0.1, thetap=0.0, gains=GAINS, a=A,
          data=("qp", "theta", "thetap", "qp_ref"), accepts=LAW),
    valid(lfb.certified_tilt, k1=K1, accepts=LAW),
    valid(lfb.k1_for_theta_tilde, theta_tilde_rad=1.2),
    valid(lfb.theta_tilde, k1=K1, accepts=LAW),
    valid(lfb.omega0_level, k1=K1, a=A, accepts=LAW),
    valid(lfb.omega1_level, gains=GAINS, a=A, accepts=LAW),
    valid(lfb_reaction.LFBReactionController, params=P, gains=REACTION_GAINS),
    valid(lfb_reaction.V0, theta=0.1, thetap=0.0, k1=REACTION_GAINS.k1, params=P,
          data=("theta", "thetap")),
    valid(lfb_reaction.V1, qp=0.0, theta=0.1, thetap=0.0, gains=REACTION_GAINS, params=P,
          data=("qp", "theta", "thetap", "qp_ref"), accepts=LAW),
    valid(lfb_reaction.W, qp=0.0, theta=0.1, thetap=0.0, k1=REACTION_GAINS.k1, params=P,
          data=("qp", "theta", "thetap", "qp_ref"), accepts=LAW),
    valid(lfb_reaction.Z, qp=0.0, theta=0.1, thetap=0.0, gains=REACTION_GAINS, params=P,
          data=("qp", "theta", "thetap", "qp_ref"), accepts=LAW),
    valid(lfb_reaction.law_v, qp=0.0, theta=0.1, thetap=0.0, gains=REACTION_GAINS, params=P,
          data=("qp", "theta", "thetap", "qp_ref"), accepts=LAW),
    valid(lfb_reaction.drift, theta=0.1, thetap=0.0, k1=REACTION_GAINS.k1, params=P,
          data=("theta", "thetap")),
    valid(lfb_reaction.gamma, theta=0.1, k1=REACTION_GAINS.k1, params=P, data=("theta",)),
    valid(lfb_reaction.mu, theta=0.1, k1=REACTION_GAINS.k1, params=P, data=("theta",)),
    valid(lfb_reaction.kinetic_coefficient, theta=0.1, k1=REACTION_GAINS.k1, params=P,
          data=("theta",)),
    valid(lfb_reaction.certified_tilt, k1=REACTION_GAINS.k1, params=P, accepts=LAW),
    valid(lfb_reaction.characteristic_polynomial, params=P, gains=REACTION_GAINS),
    valid(lfb_reaction.design_lfb_reaction, params=P, theta_tilde_rad=1.2),
    valid(lfb_reaction.groups, params=P),
    valid(lfb_reaction.k1_for_theta_tilde, theta_tilde_rad=1.2, params=P),
    valid(lfb_reaction.k1_lower_bound, params=P),
    valid(lfb_reaction.omega0_level, k1=REACTION_GAINS.k1, params=P, accepts=LAW),
    valid(lfb_reaction.omega1_level, gains=REACTION_GAINS, params=P, accepts=LAW),
    valid(lfb_reaction.slowest_rate_bound, params=P, k1=REACTION_GAINS.k1, accepts=LAW),
    valid(lfb_reaction.theta_tilde, k1=REACTION_GAINS.k1, params=P, accepts=LAW),
    valid(lqr.LQRController, params=P, K=LQR.K),
    valid(twr.LQRController.lqr, params=P),
    valid(lqr.gain_for_polynomial, params=P, coefficients=[1.0, 10.0, 35.0, 50.0]),
    valid(lqr.lqr_gain, params=P, q=(1.0, 100.0, 1.0), r=0.01),
    valid(lqr.reduced_linearisation, params=P),
    # twr.plants
    valid(model.dynamics, params=P, state=STATE, torque=1.0, data=("state", "torque")),
    valid(model.energy, params=P, state=STATE, data=("state",)),
    valid(model.holding_torque, params=P, theta=0.1, data=("theta",)),
    valid(model.linearise, params=P),
    valid(model.normalised_dynamics, params=P, nstate=STATE, u=0.1, data=("nstate", "u")),
    valid(model.power, params=P, state=STATE, torque=1.0, data=("state", "torque")),
    valid(model.to_normalised_input, params=P, torque=1.0, data=("torque",)),
    valid(model.to_normalised_speed, params=P, speed=0.5, data=("speed",)),
    valid(model.to_normalised_state, params=P, state=STATE, data=("state",)),
    valid(model.to_physical_input, params=P, u=0.1, data=("u",)),
    valid(model.to_physical_state, params=P, nstate=STATE, data=("nstate",)),
    valid(paper.accelerations, params=P, theta=0.1, thetadot=0.0, torque=1.0,
          data=("theta", "thetadot", "torque")),
    valid(paper.holding_torque, params=P, theta=0.1, data=("theta",)),
    valid(paper.linearisation, params=P, k=1.0, accepts={"k": "zero"}),
    valid(paper.normalised, params=P, theta=0.1, thetap=0.0, u=0.1, rho=1.0,
          data=("theta", "thetap", "u"), accepts={"rho": "zero huge"}),
    valid(paper.pfl_accelerations, params=P, theta=0.1, v=0.1, data=("theta", "v")),
    valid(paper.pfl_input, params=P, theta=0.1, thetap=0.0, v=0.1,
          data=("theta", "thetap", "v")),
    valid(paper.planar_power, params=P, xdot=0.1, thetadot=0.0, torque=1.0, k=1.0,
          data=("xdot", "thetadot", "torque"), accepts={"k": "zero"}),
    valid(paper.solve, params=P, theta=0.1, thetadot=0.0, torque=1.0, body_torque=1.0,
          data=("theta", "thetadot", "torque", "body_torque")),
    valid(reaction.accelerations, params=P, theta=0.1, thetadot=0.0, torque=1.0,
          data=("theta", "thetadot", "torque")),
    valid(reaction.holding_torque, params=P, theta=0.1, data=("theta",)),
    valid(reaction.pfl_accelerations, params=P, theta=0.1, thetap=0.0, v=0.1,
          data=("theta", "thetap", "v")),
    valid(reaction.pfl_input, params=P, theta=0.1, thetap=0.0, v=0.1,
          data=("theta", "thetap", "v")),
    valid(reaction.rest_pieces, params=P, theta=0.1, accepts={"theta": "zero negative huge"}),
    valid(reaction.rho, params=P),
    valid(turning.accelerations, params=P, state=TURN_STATE, tau_L=1.0, tau_R=-1.0,
          data=("state", "tau_L", "tau_R")),
    valid(turning.derivatives, params=P, state=TURN_STATE, tau_L=1.0, tau_R=-1.0,
          data=("state", "tau_L", "tau_R")),
    valid(turning.energy, params=P, state=TURN_STATE, data=("state",)),
    valid(turning.linearise, params=P),
    valid(turning.yaw_inertia, params=P, theta=0.1, data=("theta",)),
    # twr.hardware
    valid(contact.contact_forces, params=P, state=STATE, torque=1.0, data=("state", "torque")),
    valid(contact.wheel_traction, params=P, state=STATE, torque=1.0, data=("state", "torque")),
    valid(contact.friction_demand, f_t=1.0, f_n=400.0, data=("f_t", "f_n")),
    valid(contact.contact_summary, params=P, t=TRAJ.t, states=STATE_SERIES,
          torques=TORQUE_SERIES, data=("t", "states", "torques"),
          nan_result="liftoff_time_s: no wheel lifted off"),
    valid(contact.liftoff_index, params=P, states=STATE_SERIES, torques=TORQUE_SERIES,
          data=("states", "torques")),
    valid(contact.min_normal_force_N, params=P, states=STATE_SERIES, torques=TORQUE_SERIES,
          data=("states", "torques")),
    valid(contact.peak_friction_demand, params=P, states=STATE_SERIES, torques=TORQUE_SERIES,
          data=("states", "torques")),
    valid(contact.mu_lower_bound, params=P, theta0=0.3, accepts={"theta0": "zero negative"}),
    valid(contact.mu_lower_bound_search, params=P, theta0=0.3, n=201, zooms=1,
          accepts={"theta0": "zero negative", "zooms": "zero"}),
    valid(contact_turning.contact_summary, params=P, t=[0.0, 0.01], states=TURN_SERIES,
          tau_L=[1.0, 1.0], tau_R=[-1.0, -1.0], data=("t", "states", "tau_L", "tau_R"),
          nan_result="liftoff_time_s: no wheel lifted off"),
    valid(contact_turning.wheel_forces, params=P, state=TURN_STATE, tau_L=1.0, tau_R=-1.0,
          data=("state", "tau_L", "tau_R")),
    valid(contact_turning.liftoff_turn_rate, params=P, speed=0.5,
          accepts={"speed": "zero negative huge"}),
    valid(contact_turning.steady_turn, params=P, speed=0.5, yaw_rate=0.3,
          accepts={"speed": "zero negative", "yaw_rate": "zero negative"}),
    valid(contact_turning.steady_turn_pitches, params=P, yaw_rate=0.3,
          accepts={"yaw_rate": "zero negative huge"}),
    valid(estimators.ComplementaryFilter,
          accepts={"speed_time_constant": "zero huge", "time_constant": HUGE,
                   "bias_gain": "zero huge"}),
    valid(estimators.KalmanFilter, accepts={"torque_std": HUGE}),
    valid(estimators.kalman_design, params=P, period=0.005, instruments=SENSORS,
          torque_std=0.1),
    valid(instruments.Gyro, noise_std=0.01, bias=0.01,
          accepts={"noise_std": "zero", "bias": "zero negative", "bias_std": "zero",
                   "bias_walk": "zero"}),
    valid(instruments.Accelerometer, noise_std=0.01, height=0.1,
          accepts={"noise_std": "zero", "height": "zero negative"}),
    valid(instruments.Encoder, counts_per_rev=1920, accepts={"counts_per_rev": "zero"}),
    valid(instruments.Instruments, gyro=SENSORS.gyro, seed=1, accepts={"seed": "zero"}),
    valid(instruments.InstrumentRun, spec=SENSORS, n=2, n_samples=3, period=0.005,
          radius=P.r, g=P.g, accepts=dict.fromkeys(("period", "radius", "g"), HUGE)),
    valid(motor.MotorModel, **{k: getattr(MOTOR, k) for k in MOTOR.__dataclass_fields__},
          accepts={"inductance": "zero", "rotor_inertia": "zero"}),
    valid(motor.MotorDrive, motor=MOTOR, params=HOBBY, n=2),
    valid(motor.from_datasheet, voltage=12.0, no_load_rpm=330.0, no_load_current=0.2,
          stall_torque=14.0, stall_current=5.5, gear_ratio=30.0,
          accepts={"rotor_inertia": "zero", "inductance": "zero"}),
    valid(sensing.SensorModel, noise_std=(0.0, 0.0, 0.01, 0.01), delay_periods=1,
          accepts={"noise_std": "zero", "delay_periods": "zero", "seed": "zero"}),
    valid(sensing.DelayLine, delay=2, idle=0.0, accepts={"delay": "zero"},
          skip={"idle": "what is applied before the first delayed output: any law's output"}),
    # twr.design
    valid(design.design_lfb, params=P, theta_tilde=1.2),
    valid(design.lfb_characteristic_polynomial, params=P, gains=GAINS),
    valid(design.lfb_physical_polynomial, params=P, gains=GAINS),
    valid(design.lfb_poles, params=P, gains=GAINS),
    valid(design.lfb_gains, params=P, theta_tilde=1.2),
    valid(design.lqr_default_weights, params=P, theta_tilde=1.2),
    valid(design.lqr_family, params=P, q_speed=2.0, accepts={"q_speed": HUGE}),
    valid(design.paper_scaling_gains, params=P, theta_tilde=1.2),
    valid(design.settling_lower_bound, rate=2.0, accepts={"rate": HUGE}),
    valid(design.slowest_rate, params=P, gains=GAINS),
    valid(design.slowest_rate_bound, params=P, k1=K1, accepts={"k1": HUGE}),
    valid(design.tradeoff_curve, params=P, theta_tilde_deg=[60.0, 70.0],
          accepts={"margin_deg": "zero", "reference_pitch_deg": "zero negative",
                   "theta_tilde_deg": "shape"}),
    # twr.analysis
    valid(margins.bisect_threshold, stable=lambda x: x < 2.0, lo=1.0, hi=4.0,
          accepts=dict.fromkeys(("lo", "hi"), "zero negative huge")),  # refused by the predicate
    valid(margins.controller_margins, params=P, controller=LQR),
    valid(margins.loop_gain, params=P, controller=LQR),
    valid(margins.loop_margins, params=P, K=LQR.K),
    valid(margins.loop_transfer, params=P, K=LQR.K),
    valid(metrics.ise, t=SERIES_T, y=SERIES_Y, data=("t", "y"),
          accepts={"target": "zero negative huge"}),
    valid(metrics.overshoot_pct, y=SERIES_Y, data=("y",), accepts={"target": "zero negative huge"},
          nan_result="NaN: a signal that starts on its target has no overshoot ratio"),
    valid(metrics.peak_abs, y=SERIES_Y, data=("y",), nan_result="NaN: no finite sample"),
    valid(metrics.rms_error, t=SERIES_T, y=SERIES_Y, target=0.0, data=("t", "y"),
          accepts={"target": "zero negative huge"}),
    valid(metrics.settling_time, t=SERIES_T, y=SERIES_Y, target=0.0, data=("t", "y"),
          accepts={"target": "zero negative huge"}, nan_result="NaN: never settled"),
    valid(metrics.settling_time_pitch, traj=TRAJ, nan_result="NaN: never settled"),
    valid(metrics.settling_time_speed, traj=TRAJ, absolute_m_s=0.05, accepts={"absolute_m_s": HUGE},
          nan_result="NaN: never settled"),
    valid(metrics.torque_energy, t=SERIES_T, torque=SERIES_Y, data=("t", "torque")),
    valid(motor_limits.largest_recoverable_tilt, params=HOBBY, controller=LQR, motor=None,
          t_final=0.1, step_deg=30.0, max_deg=60.0,
          nan_result="NaN currents and torques: no tilt was recovered"),
    valid(motor_limits.tilt_grid, step_deg=10.0, max_deg=40.0),
    valid(motor_limits.winding_current, torque=1.0, motor=MOTOR, data=("torque",)),
    valid(region.empirical_roa, params=P, controller=LQR, theta_deg=[5.0], rate_deg_s=[0.0],
          t_final=0.05, dt=0.001, nan_result="max_v1_increase_certified: an LQR has no V1",
          accepts={"theta_deg": "shape", "rate_deg_s": "shape", "speed": "zero negative huge",
                                           "speed_ref": "zero negative huge"}),
    valid(region.level_set_grid, params=P, lfb=LFB, theta_deg=[5.0], rate_deg_s=[0.0],
          accepts={"speed": "zero negative huge", "speed_ref": "zero negative huge",
                   "theta_deg": "shape", "rate_deg_s": "shape"}),
    valid(region.levels, params=P, lfb=LFB),
    valid(region.search_printed_counterexample, params=P,
          lfb=twr.LFBController(P, GAINS, variant="printed"), n_samples=4, t_final=0.05,
          accepts={"speed_ref": "zero negative huge", "seed": "zero"}),
    valid(region.wilson_interval, successes=3, n=10,
          accepts={"successes": "zero", "n": "zero huge"},
          nan_result="NaN: no trials (n = 0), no interval"),
    valid(region.confusion_matrix, certified=[True, False], outcome=[1, 0]),
    # the rest of twr.analysis
    valid(motor_limits.recovery, traj=BATCH, tilts=[5.7, 2.9], motor=None,
          nan_result="NaN currents: no motor"),
    valid(sos.monomials, n=2, low=0, high=2, accepts={"low": "zero", "high": "zero"}),
    valid(sos.rational, x=0.25, accepts={"x": "zero negative huge"}),
    valid(sos.min_eigenvalue_with_margin, G=[[2.0, 0.0], [0.0, 1.0]]),
    valid(sos_region.closed_loop_polynomials, params=P, K=LQR.K, plant="paper"),
    valid(sos_region.lfb_rest_tilt_deg, lfb=LFB, n=201,
          accepts={"speed_ref": "zero negative huge"}),
    # the rest of twr.design
    valid(matching.loop_settling_time, traj=TRAJ, nan_result="NaN: never settled"),
    valid(matching.match_polynomial, params=P, lfb=LFB,
          nan_result="value: no weight is tuned, Ackermann places the poles"),
    valid(matching.numerical_closed_loop_polynomial, params=P, controller=LQR),
    valid(pareto.lqr_grid, params=P, q_speed=[1.0], q_rate=[1.0], r=[0.01],
          accepts=dict.fromkeys(("q_speed", "q_rate", "r"), "shape")),  # any number of values
    valid(pareto.refined_weights, front_weights=[(1.0, 1.0, 0.01)], steps=(1.0, 1.0, 1.0),
          known=[(1.0, 1.0, 0.01)]),
    valid(pareto.front, settling=[1.0, 2.0], cost=[2.0, 1.0], data=("settling", "cost")),
    valid(pareto.log_steps, **{"*axes": [[1.0, 10.0, 100.0]]}, aliases={"*axes": "axes"},
          accepts={"*axes": "shape"}),
    valid(pareto.place_on_front, settling=[1.0, 2.0], cost=[2.0, 1.0], point_settling=1.5,
          point_cost=1.5, data=("settling", "cost"), nan_result="NaN: no LQR settles as fast",
          accepts={"point_settling": "nan +inf -inf huge zero negative", "point_cost": HUGE}),
    valid(settling_search.SearchSettings, popsize=2, maxiter=1,
          accepts={"speed_ref_m_s": "zero negative huge", "seed": "zero"}),
    valid(settling_search.settling_score, params=P, gains=GAINS,
          settings=settling_search.SearchSettings(t_final_pitch_s=0.1, dt_s=0.002)),
    # twr.figures
    valid(animation.frame_times, traj=TRAJ, fps=20.0, speed=1.0, max_frames=3),
    valid(region_plot.region_figure, lfb=LFB, grid=region_plot.plane_grid(LFB, n=5),
          accepts={"speed": "zero negative huge", "speed_ref": "zero negative huge"},
          skip={"grid": "plane_grid's pair of axes, each checked by its own name"}),
    valid(compare.compare, params=P, controllers=[LQR, LFB], initial_state=STATE, t_final=0.05,
          data=("initial_state",),
          then=lambda runs: [reported_states(r.trajectory) for r in runs]),
    valid(drawing.render_rgb, params=P, state=STATE, size=(40, 30)),
    valid(drawing.robot_extent, params=P),
    valid(plotting.subplots, figsize=(2.0, 2.0)),
    valid(region_plot.plane_grid, lfb=LFB, n=5),
    # twr.firmware
    valid(complementary.complementary_header, spec=estimators.ComplementaryFilter(),
          command="twr export-c", **FIRMWARE_CONSTANTS,
          accepts={"height": "zero negative", "radius": HUGE}),
    valid(complementary.estimator_files, kind="complementary", params=P, period=0.005,
          command="twr export-c", accepts={"accel_height": "zero negative"}),
    valid(config.c_literal, x=1.5, accepts={"x": "zero negative huge"}),
    valid(config.real_literal, x=1.5, name="x", accepts={"x": "zero negative"}),
    valid(config.hardware_record, control_period=0.005, torque_limit=5.0),
    valid(config.config_header, params=P, controller=LQR, command="twr export-c"),
    valid(export.export_c, params=P, controller=LQR, out=fresh_folder(), command="twr export-c",
          control_period=0.005, torque_limit=5.0, force=True),
    valid(kalman.kalman_header, design=estimators.kalman_design(P, 0.005, SENSORS, 0.1),
          radius=P.r, command="twr export-c", settings="mpu6050", accepts={"radius": HUGE}),
    valid(kalman.kalman_export, params=P, period=0.005, instruments=SENSORS, motor=None,
          command="twr export-c", sensors="mpu6050"),
    valid(sil_process.TimeLimits),
    # the rest of twr.hardware
    valid(estimators.start_feedback, estimator=estimators.KalmanFilter(), instruments=SENSORS,
          params=P, period=0.005, n=2, n_samples=3),
    # twr.interop
    valid(control_interop.plant_system, params=P),
    valid(control_interop.controller_system, controller=LQR, torque_limit=5.0,
          accepts={"torque_limit": HUGE}),
    valid(control_interop.closed_loop, params=P, controller=LQR, torque_limit=5.0,
          accepts={"torque_limit": HUGE}),
    valid(control_interop.linearised_plant, params=P),
    valid(control_interop.lqr_loop_transfer, params=P, K=LQR.K),
    valid(gym_config.make_config, speed_ref=0.1, noise=(0.0, 0.0, 0.01, 0.01), delay=1,
          torque_limit=5.0, accepts={"speed_ref": "zero negative", "noise": "zero",
                                      "delay": "zero", "torque_limit": HUGE}),
    valid(gym_core.actions_of, action=[1.0], n=1, limit=5.0, accepts={"limit": HUGE}),
    valid(gym_core.start_states, value=STATE, n=1, aliases={"value": "start"}),
    valid(gym_env.spaces_of, config=GYM),
    valid(sweep_compute.run_chunk, spec=SWEEP, k=0, accepts={"k": "zero"}),
    valid(sweep_compute.run_rows, spec=SWEEP, rows=np.arange(1), accepts={"rows": "shape"}),
    valid(sweep_run.check_scheduler, scheduler="processes", workers=2),
    # the rest of twr.params, twr.robot, twr.report, twr.util
    valid(twr.params.finite_real, value=1.0, name="value", accepts={"value": "zero negative huge"}),
    valid(twr.params.whole_number, value=1, name="value", accepts={"value": "zero huge"},
          skip=dict.fromkeys(("low", "high"), "the range a caller states, not a value checked")),
    valid(twr.params.real_values, value=[1.0], name="value", data=("value",)),
    valid(twr.params.real_array, value=[1.0], name="value", accepts={"value": "shape"}),
    valid(twr.params.check_reals, value=[1.0], data=("value",)),
    valid(twr.save_params, params=P, path=fresh_folder().with_suffix(".toml")),
    valid(Robot, params=P),
    valid(web_link, pitch0=5.0, accepts={"pitch0": "zero negative huge"}),
    valid(Progress, total=3, enabled=False),
    valid(make_server, root=Path("."), port=0, then=closed, accepts={"port": "zero"}),
    # the rest of twr.sim
    valid(batching.RobotBatch, members=(P, HOBBY)),
    valid(batching.MemberwiseController, controllers=[LQR, LFB], assignment=[0, 1],
          accepts={"assignment": "shape"}),  # any number of members
    valid(batching.LinearGainBatch, gains=[LQR.K, LQR.K]),
    valid(batching.PerMemberLimit, controller=LQR, limits=[5.0, 6.0],
          accepts={"limits": "+inf shape"}),  # inf: that member unlimited
    valid(batching.Group, controller=LQR, states=STATES, torque_limit=5.0,
          accepts={"torque_limit": HUGE}),
    valid(batching.simulate_groups, params=P, groups=[batching.Group(LQR, STATES)],
          t_final=0.05, then=lambda runs: [reported_states(r) for r in runs]),
    valid(binding.c_params, params=P),
    valid(binding.c_controller, controller=LQR),
    valid(binding.c_lfb_reaction, controller=REACTION_LFB),
    valid(binding.control, controller=LQR, states=STATES, data=("states",),
          accepts={"speed_ref": "zero negative huge"}, nan_result=NONFINITE),
    valid(binding.dynamics, params=P, states=STATES, torques=[1.0, -1.0],
          data=("states", "torques")),
    valid(binding.lfb_in_region, controller=LFB, states=STATES, data=("states",),
          accepts={"speed_ref": "zero negative huge"}),
    valid(binding.lfb_v, controller=LFB, nstates=STATES, data=("nstates",),
          accepts={"qp_ref": "zero negative huge"}, nan_result=NONFINITE),
    valid(binding.lfb_v1, controller=LFB, states=STATES, data=("states",),
          accepts={"speed_ref": "zero negative huge"}, nan_result=NONFINITE),
    valid(binding.rk4_batch, x0=STATES, data=("x0",), dt=0.001, n_steps=10, record_every=1,
          params=P,
          controller=LQR, speed_ref=0.0, torque_limit=None, hold_steps=1,
          fall_angle=math.pi / 2, then=lambda out: out[1], nan_result=NONFINITE,
          accepts={"speed_ref": "zero negative huge", "fall_angle": "huge", "hold_steps": "None"}),
    valid(binding.rk4_step, params=P, states=STATES, torques=[1.0, -1.0], dt=0.001,
          data=("states", "torques")),
    valid(binding.rollout_final, x0=STATES, params=P, controller=LQR, t_final=0.05, data=("x0",),
          accepts={"speed_ref": "zero negative huge", "fall_angle": "huge"}, nan_result=NONFINITE),
    valid(checks.c_states, states=STATES, data=("states",)),
    valid(checks.c_scalar, value=1.0, name="value", accepts={"value": "zero negative huge"}),
    valid(c_reaction.reaction_control, controller=REACTION_LFB, states=STATES, data=("states",),
          accepts={"speed_ref": "zero negative huge"}, nan_result=NONFINITE),
    valid(c_reaction.reaction_dynamics, params=P, states=STATES, torques=[1.0, -1.0],
          data=("states", "torques")),
    valid(c_reaction.reaction_lfb_in_region, controller=REACTION_LFB, states=STATES,
          data=("states",), accepts={"speed_ref": "zero negative huge"}),
    valid(c_reaction.reaction_lfb_v1, controller=REACTION_LFB, states=STATES, data=("states",),
          accepts={"speed_ref": "zero negative huge"}, nan_result=NONFINITE),
    valid(c_reaction.reaction_rk4_step, params=P, states=STATES, torques=[1.0, -1.0], dt=0.001,
          data=("states", "torques")),

    valid(loop.saturate, torque=[1.0, -9.0], torque_limit=5.0, data=("torque",),
          accepts={"torque_limit": HUGE}),
    valid(loop.sim_status, control_status=[0, 1]),
    valid(loop.terminal_status, state=STATES, fall_angle=1.0, data=("state",),
          accepts={"fall_angle": HUGE}),
    valid(mujoco.mjcf, params=P, mu=1.0),
    valid(mujoco.MujocoRobot, params=P, plant="paper", mu=1.0),
    valid(mujoco.run, params=P, plant="reaction", mu=1.0, initial_state=STATE, t_final=0.02,
          controller=LQR, accepts={"speed_ref": "zero negative"}),
    valid(simulate_module.simulate_spec, spec=SPEC, initial_state=STATES, data=("initial_state",),
          then=reported_states),
    valid(simulate_module.simulate_substepped, params=P, controller=LQR, initial_state=STATE,
          t_final=0.05, then=reported_states, data=("initial_state",)),
    valid(simulate_module.resolve_engine, engine="auto", spec=SPEC),
    valid(simulate_module.memory_estimate, n_members=2, spec=SPEC, accepts={"n_members": HUGE}),
    valid(slip.energy_with_spin, params=P, state6=STATE6, data=("state6",)),
    valid(slip.slip_accelerations, params=P, state6=STATE6, torque=1.0, mu=0.5, sign=1.0,
          plant="paper", data=("state6",), accepts={"torque": "zero negative huge",
                                                     "sign": "negative"}),
    valid(slip.run_slip, params=P, controller=LQR, plant="paper", mu=1.0, initial_state=STATE,
          t_final=0.05, accepts={"speed_ref": "zero negative huge"}),
    valid(trajectory.select, traj=BATCH, members=[0], then=reported_states,
          accepts={"members": "shape"}),
]  # fmt: skip

REGISTRY = {callable_name(e.target): e for e in _ENTRIES}
assert len(REGISTRY) == len(_ENTRIES), "a callable registered twice"
