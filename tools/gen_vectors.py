"""Write the test vectors of libtwr from the Python reference (tests/vectors/*.txt).

The C tests (csrc/tests) and the Python tests (tests/test_vectors.py) read the same files;
``--check`` regenerates them in memory and fails when the committed files drift from the
reference (the records computed through LAPACK to their tolerance in tests/tolerances.py, since
their last digits follow the processor: see ``drift``).

Format: plain text, one record per line, ``#`` starts a comment. A line starts with a
keyword and continues with numbers written by ``repr`` (shortest round-trip decimal; nan,
inf, -inf as such):

- ``robot M m I Ip l r g`` (SI) sets the robot of the following lines;
- ``lfb k1 kd kv kw variant guard`` (variant 0 corrected, 1 printed) sets the LFB law;
- ``lqr K0 K1 K2 K3 include_position`` sets the linear law;
- ``lfbr k1 kd kv kw guard`` sets the reaction plant's LFB law (reaction_lfb.txt);
- ``plant code`` (0 paper, 1 reaction: ``twr_plant_kind``) sets the plant of the rollouts
  that follow (reaction_rollout.txt);
- ``config dt n_steps speed_ref torque_limit hold_steps record_every fall_angle`` sets the
  rollout settings (torque_limit 0: none; hold_steps 0: continuous);
- ``lqrP P00 P01 ...`` gives the linear law before it its cost matrix (row-major), whose
  z' P z the rollouts' metrics observe (metrics_rollout.txt: ``twr_controller_lqr_cost``);
- ``case ...`` is one evaluation; its columns are listed in the file's header.

The sampled loop with the hardware (sensed_rollout.txt, ``twr_rollout_sensed``) adds, after
``config``: ``sensed n_samples delay_periods estimator accel_height encoder_step`` (estimator
0 none, 1 complementary, 2 Kalman), ``motor`` with the fields of ``twr_motor``, ``cf`` with
those of ``twr_complementary_config``, ``kalA kalB kalC kalD kalK kalr`` with the Kalman
design (row-major) and the wheel radius, and the random numbers of every member and sample
(member-major): ``noise`` (added to the state the law sees) or ``draw`` (gyro bias, gyro
noise, accelerometer forward and up noise), drawn exactly as the numpy engine draws them.

Every case ends with ``cond``: a finite-difference estimate of the relative condition
number of its outputs with respect to its inputs. An implementation that differs from the
reference by an ulp in sin/cos behaves like an input perturbed by an ulp, so comparisons
scale their tolerance by ``max(1, cond)``.
"""

from __future__ import annotations

import argparse
import dataclasses
import importlib.util
import math
import sys
from pathlib import Path

import numpy as np

from twr.controllers import ControlOutput, ControlStatus, LFBController, LFBGains, LQRController
from twr.controllers.lfb import law_v
from twr.controllers.lfb_reaction import LFBReactionController, design_lfb_reaction
from twr.controllers.lfb_reaction import theta_tilde as reaction_theta_tilde
from twr.design import PAPER_THETA_TILDE_DEG, design_lfb, lqr_family, paper_scaling_gains
from twr.hardware.estimators import ComplementaryFilter, KalmanFilter, kalman_design
from twr.hardware.instruments import INSTRUMENT_PRESETS, Encoder
from twr.hardware.motor import PRESET_MOTORS
from twr.hardware.sensing import SensorModel
from twr.params import RobotParams, preset
from twr.plants import PLANT_CODES
from twr.plants.model import THETA, XDOT, to_normalised_speed, to_normalised_state
from twr.sim.engines import numpy_rk4
from twr.sim.engines.libtwr_sensed import ESTIMATORS, complementary_constants, motor_constants
from twr.sim.loop import LoopSpec
from twr.sim.simulate import simulate
from twr.sim.stepmetrics import FIELDS

ROOT = Path(__file__).resolve().parent.parent
OUT = ROOT / "tests" / "vectors"
SEED = 20240614
#: Relative step of the finite differences behind ``cond``.
FD_STEP = 1e-7

HEADER = (
    "# libtwr test vectors: {what}\n"
    "# Written by tools/gen_vectors.py from the Python reference; do not edit, regenerate.\n"
    "# Columns of 'case': {columns}\n"
)


def fmt(values) -> str:
    """Numbers as shortest round-trip decimals (repr), space separated."""
    return " ".join(
        repr(float(v)) if not isinstance(v, int | bool) else str(int(v)) for v in values
    )


def robot_line(p: RobotParams) -> str:
    return "robot " + fmt([p.M, p.m, p.I, p.Ip, p.l, p.r, p.g])


def condition(fn, inputs) -> float:
    """max over inputs j and outputs i of |f_i(s + h_j e_j) - f_i(s)| / (FD_STEP max(1, |f_i|))
    with h_j = FD_STEP max(1, |s_j|): how much a relative perturbation of the inputs moves
    the outputs, relative to their size (inf where an output flips status or overflows)."""
    inputs = np.asarray(inputs, dtype=float)
    base = np.asarray(fn(inputs), dtype=float)
    if not np.all(np.isfinite(inputs)):
        return 0.0
    worst = 0.0
    with np.errstate(all="ignore"):
        for j in range(inputs.size):
            step = inputs.copy()
            step[j] += FD_STEP * max(1.0, abs(inputs[j]))
            moved = np.asarray(fn(step), dtype=float)
            both_nan = np.isnan(base) & np.isnan(moved)
            same = (base == moved) | both_nan
            diff = np.where(same, 0.0, np.abs(moved - base))
            rel = diff / (FD_STEP * np.maximum(1.0, np.abs(base)))
            rel = np.where(np.isnan(rel), np.inf, rel)
            worst = max(worst, float(np.max(rel)))
    return float(f"{worst:.3g}") if math.isfinite(worst) else math.inf


def special_states(theta_tilde: float, k1: float, guard: float) -> list[list[float]]:
    """Edge cases: upright, both sides of the singular guard, large angles, non-finite and
    huge entries."""
    c_edge_in = math.sqrt((1.0 - guard * 1.001) / k1)  # |1 - k1 c^2| just above the guard
    c_edge_out = math.sqrt((1.0 - guard * 0.999) / k1)  # just inside the guard: SINGULAR
    states = [
        [0.0, 0.0, 0.0, 0.0],
        [0.0, 0.0, 1e-9, 0.0],
        [0.5, -0.3, 0.2, -0.4],
        [0.0, 0.0, math.acos(c_edge_in), 0.0],
        [0.0, 0.2, -math.acos(c_edge_in), 0.3],
        [0.0, 0.0, math.acos(c_edge_out), 0.0],
        [0.0, 0.0, theta_tilde, 0.0],
        [0.0, 0.0, theta_tilde * 0.999, 0.1],
        [0.0, 0.0, math.radians(85.0), 0.0],
        [0.0, 0.0, math.radians(89.0), 1.0],
        [0.0, 0.0, math.radians(135.0), -2.0],
        [0.0, 0.0, math.radians(179.0), 0.5],
        [0.0, 0.0, -3.0, 0.0],
        [0.0, 1.0, 10.0, 0.0],
        [0.0, 0.0, 100.0, 0.2],
        [0.0, 0.0, 1.0e4, 0.0],
        [0.0, 0.0, 0.3, 1e200],
        [0.0, 1e300, 0.1, 0.0],
        [math.nan, 0.0, 0.0, 0.0],
        [0.0, math.nan, 0.0, 0.0],
        [0.0, 0.0, math.nan, 0.0],
        [0.0, 0.0, 0.0, math.nan],
        [math.inf, 0.0, 0.0, 0.0],
        [0.0, -math.inf, 0.0, 0.0],
        [0.0, 0.0, math.inf, 0.0],
        [0.0, 0.0, 0.0, -math.inf],
    ]
    return states


def random_states(rng, n: int, theta_max: float) -> list[list[float]]:
    x = rng.uniform(-2.0, 2.0, n)
    xdot = rng.uniform(-2.0, 2.0, n)
    theta = rng.uniform(-theta_max, theta_max, n)
    thetadot = rng.uniform(-3.0, 3.0, n)
    return np.column_stack([x, xdot, theta, thetadot]).tolist()


def lfb_setups(p: RobotParams):
    """(controller, speed_ref) pairs: the paper's scaling at theta_tilde = 86 deg, a
    designed-looking set at 60 deg with a speed reference, the printed variant, and k1
    just above 1 (theta_tilde ~ 0.06 deg)."""
    paper = paper_scaling_gains(p, math.radians(PAPER_THETA_TILDE_DEG))
    return [
        (LFBController(p, paper), 0.0),
        (LFBController(p, LFBGains(k1=4.0, kd=2.5, kv=1.7, kw=0.6)), 0.4),
        (LFBController(p, paper, variant="printed"), -0.25),
        (
            LFBController(p, LFBGains(k1=1.0 + 1e-6, kd=1.0, kv=1.0, kw=1.0), singular_guard=1e-7),
            0.0,
        ),
    ]


def lfb_outputs(ctrl: LFBController, state, speed_ref: float):
    """torque, status, v (unguarded, normalised), V1, in_region at one physical state."""
    state = np.asarray(state, dtype=float)
    out = ctrl(state[None, :], speed_ref)
    n = to_normalised_state(ctrl.params, state)
    qp_ref = to_normalised_speed(ctrl.params, speed_ref)
    with np.errstate(all="ignore"):
        v = law_v(n[XDOT], n[THETA], n[3], ctrl.gains, ctrl.params.a, qp_ref, ctrl.variant)
        v1 = ctrl.lyapunov(state, speed_ref)
        inside = ctrl.in_region(state, speed_ref)
    return [float(out.torque[0]), int(out.status[0]), float(v), float(v1), bool(inside)]


def lfb_file(rng) -> str:
    p = preset("paper")
    cols = "x xdot theta thetadot speed_ref torque status v V1 in_region cond"
    lines = [
        HEADER.format(
            what="the LFB law (torque, status), v of eq. 16, V1 and the Omega_1 monitor",
            columns=cols,
        ).rstrip("\n")
    ]
    lines.append(robot_line(p))
    for ctrl, ref in lfb_setups(p):
        g = ctrl.gains
        lines.append(
            "lfb "
            + fmt([g.k1, g.kd, g.kv, g.kw])
            + " "
            + str(0 if ctrl.variant == "corrected" else 1)
            + " "
            + fmt([ctrl.singular_guard])
        )
        states = special_states(ctrl.theta_tilde, g.k1, ctrl.singular_guard)
        states += random_states(rng, 40, min(1.5, ctrl.theta_tilde * 1.2))
        for s in states:
            outs = lfb_outputs(ctrl, s, ref)

            def f(inputs, ctrl=ctrl, ref=ref):
                o = lfb_outputs(ctrl, inputs, ref)
                return [o[0], o[1], o[2], o[3], o[4]]

            lines.append("case " + fmt([*s, ref]) + " " + fmt(outs) + " " + fmt([condition(f, s)]))
    return "\n".join(lines) + "\n"


def lqr_file(rng) -> str:
    p = preset("paper")
    cols = "x xdot theta thetadot speed_ref torque status cond"
    lines = [HEADER.format(what="the linear law T = -K z", columns=cols).rstrip("\n")]
    lines.append(robot_line(p))
    ctrls = [
        (LQRController.lqr(p), 0.3),
        (LQRController.lqr(p, q=(1.0, 1.0, 10.0, 1.0), r=1e-3, include_position=True), 0.0),
    ]
    for ctrl, ref in ctrls:
        K = list(ctrl.K) + [0.0] * (4 - len(ctrl.K))
        lines.append("lqr " + fmt(K) + " " + str(int(ctrl.include_position)))
        states = special_states(1.5, 2.0, 1e-3) + random_states(rng, 20, 1.5)
        states.append([0.0, 0.0, 1e308, 1e308])
        for s in states:

            def f(inputs, ctrl=ctrl, ref=ref):
                out = ctrl(np.asarray(inputs, dtype=float)[None, :], ref)
                return [float(out.torque[0]), int(out.status[0])]

            outs = f(s)
            lines.append("case " + fmt([*s, ref]) + " " + fmt(outs) + " " + fmt([condition(f, s)]))
    return "\n".join(lines) + "\n"


class _HeldTorque:
    """A 'controller' that returns a fixed torque: lets the RK4 vectors come from the
    numpy engine of simulate itself (sampled control held over one step)."""

    name = "held torque"

    def __init__(self, torque: float):
        self.torque = torque

    def __call__(self, state, speed_ref: float = 0.0) -> ControlOutput:
        shape = np.shape(state)[:-1]
        return ControlOutput(
            torque=np.full(shape, self.torque),
            status=np.full(shape, ControlStatus.OK, dtype=np.int8),
        )

    def lyapunov(self, state, speed_ref: float = 0.0):
        return np.zeros(np.shape(state)[:-1])


def plant_outputs(p: RobotParams, state, torque: float, dt: float, plant: str = "paper"):
    from twr.plants.model import dynamics

    state = np.asarray(state, dtype=float)
    with np.errstate(all="ignore"):
        d = dynamics(p, state, torque, plant)
        traj = simulate(
            params=p,
            plant=plant,
            controller=_HeldTorque(torque),
            initial_state=state,
            t_final=dt,
            dt=dt,
            control_period=dt,
            engine="numpy",
            fall_angle=1e300,
        )
    return [*d.tolist(), *traj.state[1].tolist()]


def dynamics_file(rng, plant: str = "paper") -> str:
    cols = (
        "x xdot theta thetadot torque dt | dx dxdot dtheta dthetadot | "
        "x1 xdot1 theta1 thetadot1 (one RK4 step, torque held) | cond"
    )
    what = {
        "paper": "eqs. 1-2 (twr_dynamics) and one RK4 step (twr_rk4_step)",
        "reaction": "the reaction plant, eqs. 1r and 2 (twr_reaction_dynamics) and one RK4 "
        "step (twr_reaction_rk4_step)",
    }[plant]
    lines = [HEADER.format(what=what, columns=cols).rstrip("\n")]
    robots = [preset("paper"), RobotParams(M=1.2, m=0.3, I=2e-4, Ip=0.01, l=0.08, r=0.04, g=9.81)]
    for p in robots:
        lines.append(robot_line(p))
        states = [
            s
            for s in special_states(1.5, 2.0, 1e-3)
            if np.all(np.isfinite(s)) and max(abs(v) for v in s) < 1e100
        ]
        states += random_states(rng, 25, 1.5)
        torques = [0.0, 5.0, -80.0, 1000.0] + list(rng.uniform(-100, 100, len(states)))
        for i, s in enumerate(states):
            torque = float(torques[i % len(torques)])
            dt = [1e-3, 5e-3, 1e-4][i % 3]

            def f(inputs, p=p, torque=torque, dt=dt):
                return plant_outputs(p, inputs, torque, dt, plant)

            outs = f(s)
            lines.append(
                "case " + fmt([*s, torque, dt]) + " " + fmt(outs) + " " + fmt([condition(f, s)])
            )
    return "\n".join(lines) + "\n"


def _controller_line(ctrl) -> str:
    """The 'lfb', 'lfbr' or 'lqr' record of a controller."""
    g = getattr(ctrl, "gains", None)
    if isinstance(ctrl, LFBController):
        return "lfb " + fmt([g.k1, g.kd, g.kv, g.kw]) + " 0 " + fmt([ctrl.singular_guard])
    if isinstance(ctrl, LFBReactionController):
        return "lfbr " + fmt([g.k1, g.kd, g.kv, g.kw, ctrl.singular_guard])
    return "lqr " + fmt(list(ctrl.K) + [0.0]) + " 0"


def rollout_configs(p: RobotParams, plant: str):
    """(controller, dt, t_final, speed_ref, torque_limit, control_period) of each block of
    a plant's rollout vectors: on the paper's plant its LFB and LQR; on the reaction plant
    its own LFB law, the paper's law (the model mismatch of experiment M) and an LQR designed
    on the reaction plant."""
    lfb, _ = lfb_setups(p)[0]
    if plant == "paper":
        lqr = LQRController.lqr(p)
        return [
            (lfb, 1e-3, 0.6, 0.0, None, None),
            (lfb, 1e-3, 0.6, 0.5, 120.0, None),
            (lfb, 1e-3, 0.6, 0.0, 300.0, 5e-3),
            (lqr, 2e-3, 0.8, 0.0, 60.0, None),
            (lqr, 1e-3, 0.5, 0.2, None, 4e-3),
        ]
    own = LFBReactionController(p, design_lfb_reaction(p, math.radians(89.0)))
    lqr = LQRController.lqr(p, plant="reaction")
    return [
        (own, 1e-3, 0.6, 0.0, None, None),
        (own, 1e-3, 0.6, 0.3, 400.0, None),
        (own, 1e-3, 0.6, 0.0, 500.0, 5e-3),
        (lfb, 1e-3, 0.6, 0.0, None, None),
        (lqr, 2e-3, 0.8, 0.0, 60.0, None),
        (lqr, 1e-3, 0.5, 0.2, None, 4e-3),
    ]


def rollout_file(plant: str = "paper") -> str:
    """Short closed-loop rollouts of the numpy engine on ``plant``: end status, end step,
    final state. The reaction plant's file starts with a ``plant 1`` record."""
    cols = "x0 xdot0 theta0 thetadot0 | status end_step | x xdot theta thetadot (at the end)"
    what = "batch rollouts (twr_rollout) of the numpy engine"
    if plant != "paper":
        what += f" on the {plant} plant"
    lines = [HEADER.format(what=what, columns=cols).rstrip("\n")]
    if plant != "paper":
        lines.append("plant " + str(PLANT_CODES[plant]))
    p = preset("paper")
    lines.append(robot_line(p))
    lfb, _ = lfb_setups(p)[0]
    x0 = [
        [0.0, 0.0, math.radians(d), w]
        for d in (-80.0, -30.0, 0.0, 10.0, 60.0, 85.0)
        for w in (-1.0, 0.0, 1.5)
    ]
    x0 += [[0.0, 0.0, 1.6, 0.0], [math.nan, 0.0, 0.0, 0.0], [0.0, 0.0, lfb.theta_tilde, 0.0]]
    for ctrl, dt, t_final, ref, limit, period in rollout_configs(p, plant):
        lines.append(_controller_line(ctrl))
        n_steps = int(round(t_final / dt))
        hold = 0 if period is None else int(round(period / dt))
        lines.append(
            "config "
            + fmt([dt])
            + f" {n_steps} "
            + fmt([ref, limit or 0.0])
            + f" {hold} 1 "
            + fmt([math.pi / 2])
        )
        traj = simulate(
            params=p,
            controller=ctrl,
            initial_state=np.array(x0),
            t_final=t_final,
            dt=dt,
            speed_ref=ref,
            torque_limit=limit,
            control_period=period,
            engine="numpy",
            plant=plant,
        )
        for i, s in enumerate(x0):
            end = int(round(traj.end_time[i] / dt))
            lines.append(
                "case " + fmt(s) + f" {int(traj.status[i])} {end} " + fmt(traj.state[i, end])
            )
    return "\n".join(lines) + "\n"


def _digits(values, n: int) -> np.ndarray:
    """``values`` rounded to ``n`` significant digits."""
    return np.array([float(f"{v:.{n}g}") for v in np.ravel(values)]).reshape(np.shape(values))


def metrics_configs(p: RobotParams):
    """(plant, controller, dt, t_final, speed_ref, torque_limit, control_period, starts) of
    each block of the step-metric vectors: the three laws on both plants, continuous and
    sampled, from 10, 60 and 85 degrees at rest and spun at 6 and 12 rad/s (members that settle,
    fall and lift off); and issue 21's stiff LQR at 2 ms (a numerical blow-up, NUMERICAL by the
    stiffness count) from small tilts, whose blow-up stays linear: from 85 degrees at 12 rad/s
    it swings through the nonlinear loop first and the growth of |R(z)| = 3.5 per step makes
    the engines' 1e-16 differences 2e-8."""
    starts = [[0.0, 0.0, math.radians(d), w] for d in (10.0, 60.0, 85.0) for w in (0.0, 6.0, 12.0)]
    small = [[0.0, 0.0, 0.01, 0.0], [0.0, 0.0, math.radians(10.0), 0.0]]
    small += [[0.0, 0.0, math.radians(10.0), 6.0]]
    lfb = LFBController(p, design_lfb(p, math.radians(70.0)))
    own = LFBReactionController(p, design_lfb_reaction(p, math.radians(89.0)))
    lqr, lqr_r = LQRController.lqr(p), LQRController.lqr(p, plant="reaction")
    # the stiff gain and its P rounded to 6 digits, a gain placed by hand: the blow-up grows
    # the run's differences by |R(z)| = 3.5 per step, and LAPACK's last digits (another
    # processor's kernels move them by 1e-13) would become the vectors' 1e-9
    family = lqr_family(p, q_speed=1.0, q_rate=100.0, r=1e-5)
    stiff = LQRController(p, K=_digits(family.K, 6), P=_digits(family.P, 6), name="stiff")
    return [
        ("paper", lfb, 1e-3, 0.5, 0.0, 200.0, None, starts),
        ("paper", lfb, 1e-3, 0.5, 0.3, 200.0, 5e-3, starts),
        ("paper", lqr, 1e-3, 0.5, 0.2, 200.0, None, starts),
        ("paper", lqr, 1e-3, 0.5, 0.0, None, 4e-3, starts),
        ("reaction", own, 1e-3, 0.5, 0.0, 400.0, None, starts),
        ("reaction", own, 1e-3, 0.5, 0.0, 400.0, 5e-3, starts),
        ("reaction", lqr_r, 1e-3, 0.5, 0.0, 200.0, None, starts),
        ("paper", stiff, 2e-3, 0.4, 0.0, None, None, small),
    ]


def metrics_rollout_file() -> str:
    """The step metrics (stepmetrics.FIELDS) of short rollouts of the numpy engine, run
    directly (no check before the run: the stiff block ends NUMERICAL by its steps), with
    their end status and end step, from each block's starts and a non-finite one."""
    cols = "x0 xdot0 theta0 thetadot0 | status end_step | " + " ".join(FIELDS)
    what = "step metrics of batch rollouts (twr_rollout, metrics) of the numpy engine"
    lines = [HEADER.format(what=what, columns=cols).rstrip("\n")]
    p = preset("paper")
    lines.append(robot_line(p))
    for plant, ctrl, dt, t_final, ref, limit, period, starts in metrics_configs(p):
        x0 = starts + [[math.nan, 0.0, 0.0, 0.0]]
        lines.append("plant " + str(PLANT_CODES[plant]))
        lines.append(_controller_line(ctrl))
        if isinstance(ctrl, LQRController):
            lines.append("lqrP " + fmt(np.asarray(ctrl.P).reshape(-1)))
        n_steps = int(round(t_final / dt))
        hold = 0 if period is None else int(round(period / dt))
        lines.append(
            "config " + fmt([dt]) + f" {n_steps} " + fmt([ref, limit or 0.0])
            + f" {hold} {n_steps} " + fmt([math.pi / 2])
        )  # fmt: skip
        spec = LoopSpec(params=p, controller=ctrl, t_final=t_final, dt=dt, speed_ref=ref,
                        torque_limit=limit, control_period=period, plant=plant)  # fmt: skip
        with np.errstate(all="ignore"):
            run = numpy_rk4.run(np.array(x0), spec)
        for i, s in enumerate(x0):
            end = int(round(run.end_time[i] / dt))
            values = [run.metrics[k][i] for k in FIELDS]
            lines.append("case " + fmt(s) + f" {int(run.status[i])} {end} " + fmt(values))
    return "\n".join(lines) + "\n"


def reaction_lfb_setups():
    """(robot, controller, speed_ref) of the reaction plant's law: the default design at
    89 degrees (singularity past 90: capped), a k1 whose singularity lies below 90 degrees,
    the same with a speed reference, and a small robot (another r/l)."""
    p, small = preset("paper"), RobotParams(M=1.2, m=0.3, I=2e-4, Ip=0.01, l=0.08, r=0.04, g=9.81)
    return [
        (p, LFBReactionController(p, design_lfb_reaction(p, math.radians(89.0))), 0.0),
        (p, LFBReactionController(p, LFBGains(k1=1.05, kd=0.4, kv=1.3, kw=0.09)), 0.0),
        (p, LFBReactionController(p, LFBGains(k1=1.05, kd=0.4, kv=1.3, kw=0.09)), 0.4),
        (small, LFBReactionController(small, design_lfb_reaction(small, math.radians(80))), -0.2),
    ]


def reaction_lfb_outputs(ctrl, state, speed_ref: float):
    """torque, status, V1, in_region of the reaction law at one physical state."""
    state = np.asarray(state, dtype=float)
    with np.errstate(all="ignore"):
        out = ctrl(state[None, :], speed_ref)
        v1 = ctrl.lyapunov(state, speed_ref)
        inside = ctrl.in_region(state, speed_ref)
    return [float(out.torque[0]), int(out.status[0]), float(v1), bool(inside)]


def reaction_lfb_file(rng) -> str:
    cols = "x xdot theta thetadot speed_ref torque status V1 in_region cond"
    what = "the reaction plant's LFB law (torque, status), V1 and the Omega_1 monitor"
    lines = [HEADER.format(what=what, columns=cols).rstrip("\n")]
    for p, ctrl, ref in reaction_lfb_setups():
        g = ctrl.gains
        lines += [robot_line(p), "lfbr " + fmt([g.k1, g.kd, g.kv, g.kw, ctrl.singular_guard])]
        th_s = reaction_theta_tilde(g.k1, p)  # the singularity (may lie past 90 degrees)
        states = special_states(min(th_s, 3.0), 2.0, ctrl.singular_guard)
        states += [[0.0, 0.0, th_s * f, 0.0] for f in (1.0 - 1e-4, 1.0, 1.0 + 1e-4)]
        states += random_states(rng, 40, min(1.5, ctrl.theta_tilde * 1.2))
        for s in states:
            outs = reaction_lfb_outputs(ctrl, s, ref)

            def f(inputs, ctrl=ctrl, ref=ref):
                return reaction_lfb_outputs(ctrl, inputs, ref)

            def back(inputs, f=f, s=s):  # a step of the other sign: on the region's boundary
                return f(2.0 * np.asarray(s, dtype=float) - inputs)  # in_region flips there

            with np.errstate(all="ignore"):
                cond = max(condition(f, s), condition(back, s))
            lines.append("case " + fmt([*s, ref]) + " " + fmt(outs) + " " + fmt([cond]))
    return "\n".join(lines) + "\n"


def sensed_runs() -> list[dict]:
    """Short runs of the sampled loop with the hardware (keywords of :func:`simulate` and the
    starts): noise and delay on both plants and for the three laws; the Kalman filter with
    exact encoders through the motors; the complementary filter with counting encoders; an
    inductive motor under continuous control."""
    p, h = preset("paper"), preset("hobby")
    noise = (0.0, 0.05, math.radians(0.5), math.radians(5.0))
    paper = dict(params=p, starts=[[0.0, 0.0, math.radians(d), 0.0] for d in (5.0, 20.0, 40.0)])
    hobby = dict(params=h, starts=[[0.0, 0.0, math.radians(d), 0.0] for d in (2.0, 8.0, 15.0)])
    hobby_lfb = LFBController(h, design_lfb(h, math.radians(60.0)))
    imu = dataclasses.replace(INSTRUMENT_PRESETS["mpu6050"], seed=2)
    exact = dataclasses.replace(imu, encoder=Encoder(counts_per_rev=0))
    motor = PRESET_MOTORS["hobby"]
    common = dict(t_final=0.5, control_period=0.01)
    estimated = dict(controller=hobby_lfb, t_final=0.3, control_period=0.005)
    return [
        dict(**paper, **common, controller=lfb_setups(p)[0][0], sensor=SensorModel(noise, 2, 3)),
        dict(
            **paper,
            **common,
            controller=LQRController.lqr(p),
            torque_limit=60.0,
            sensor=SensorModel(noise, 1, 4),
        ),
        dict(
            **paper,
            **common,
            plant="reaction",
            sensor=SensorModel(noise, 1, 5),
            controller=LFBReactionController(p, design_lfb_reaction(p, math.radians(89.0))),
        ),
        dict(**hobby, **estimated, instruments=exact, estimator=KalmanFilter(), motor=motor),
        dict(**hobby, **estimated, instruments=imu, estimator=ComplementaryFilter()),
        dict(**hobby, controller=hobby_lfb, t_final=0.3, motor=motor.replace(inductance=1e-3)),
    ]


def _sensed_records(run: dict, n: int) -> list[str]:
    """The records after ``config`` of one run: its feedback path, motor and random numbers."""
    period, sensor, ins = run.get("control_period"), run.get("sensor"), run.get("instruments")
    estimator, motor, params = run.get("estimator"), run.get("motor"), run["params"]
    n_samples = (
        0 if period is None else int(round(run["t_final"] / 1e-3)) // int(round(period / 1e-3)) + 1
    )
    delay = 0 if sensor is None else sensor.delay_periods
    kind = 0 if estimator is None else ESTIMATORS[type(estimator)]
    height = 0.0 if ins is None else ins.accelerometer.height
    step = 0.0 if ins is None else ins.encoder.resolution
    lines = [f"sensed {n_samples} {delay} {kind} " + fmt([height, step])]
    if motor is not None:
        lines.append("motor " + fmt(list(motor_constants(motor, 1e-3).values())))
    if isinstance(estimator, ComplementaryFilter):
        values = complementary_constants(estimator, params.r, period, height).values()
        lines.append("cf " + fmt(list(values)))
    if isinstance(estimator, KalmanFilter):
        design = kalman_design(params, period, ins, estimator.torque_std, motor)
        for name in "ABCDK":
            lines.append(f"kal{name} " + fmt(np.asarray(design[name]).ravel().tolist()))
        lines.append("kalr " + fmt([params.r]))
    if estimator is not None:
        numbers = ("draw", ins.draws(n, n_samples, period))
    elif sensor is not None and any(sensor.noise_std):
        numbers = ("noise", sensor.noise(n, n_samples))
    else:
        return lines
    return lines + [numbers[0] + " " + fmt(row) for row in numbers[1].reshape(-1, 4).tolist()]


def sensed_file() -> str:
    """Short runs of the numpy engine's sampled loop with the hardware and their random
    numbers (twr_rollout_sensed): end status, end step, final state."""
    cols = "x0 xdot0 theta0 thetadot0 | status end_step | x xdot theta thetadot (at the end)"
    what = "the sampled loop with noise, delay, instruments, estimators and motors"
    lines = [HEADER.format(what=what, columns=cols).rstrip("\n")]
    for run in sensed_runs():
        run = dict(run)
        starts, plant = run.pop("starts"), run.get("plant", "paper")
        period, limit = run.get("control_period"), run.get("torque_limit")
        n_steps = int(round(run["t_final"] / 1e-3))
        hold = 0 if period is None else int(round(period / 1e-3))
        lines += [robot_line(run["params"]), f"plant {PLANT_CODES[plant]}"]
        lines.append(_controller_line(run["controller"]))
        config = f"config 0.001 {n_steps} 0.0 " + fmt([limit or 0.0]) + f" {hold} 1 "
        lines.append(config + fmt([math.pi / 2]))
        lines += _sensed_records(run, len(starts))
        traj = simulate(**run, initial_state=np.array(starts), engine="numpy")
        for i, s in enumerate(starts):
            end = int(round(traj.end_time[i] / 1e-3))
            lines.append(
                "case " + fmt(s) + f" {int(traj.status[i])} {end} " + fmt(traj.state[i, end])
            )
    return "\n".join(lines) + "\n"


def build() -> dict[str, str]:
    """File name -> text of every vector file (deterministic: seeded)."""
    rng = np.random.default_rng(SEED)
    files = {
        "lfb.txt": lfb_file(rng),
        "lqr.txt": lqr_file(rng),
        "dynamics.txt": dynamics_file(rng),
        "rollout.txt": rollout_file(),
    }
    reaction_rng = np.random.default_rng(SEED + 1)  # its own stream: the files above stay
    files["reaction_dynamics.txt"] = dynamics_file(reaction_rng, "reaction")
    files["reaction_lfb.txt"] = reaction_lfb_file(reaction_rng)
    files["reaction_rollout.txt"] = rollout_file("reaction")
    files["sensed_rollout.txt"] = sensed_file()
    files["metrics_rollout.txt"] = metrics_rollout_file()
    return files


def _tolerances():
    """tests/tolerances.py, the one table of the suite's tolerances."""
    spec = importlib.util.spec_from_file_location("tolerances", ROOT / "tests" / "tolerances.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def parse(text: str) -> list[tuple[str, list[float]]]:
    """Records (keyword, numbers) of a vector file, comments dropped."""
    records = []
    for line in text.splitlines():
        if not line.strip() or line.startswith("#"):
            continue
        key, *values = line.split()
        records.append((key, [float(v) for v in values]))
    return records


#: Records computed through LAPACK (python-control's Riccati solution, expm, the discrete
#: Riccati equation of the Kalman design): their last digits follow the processor's BLAS
#: kernels, so a regeneration compares them to a tolerance (relative to the record's largest
#: entry), and the cases computed with them (until the next robot or law) to
#: LAPACK_REGENERATION scaled by their condition: a Kalman gain that moved by 9e-12 moved the
#: estimated runs' final pitch rate by 1.8e-12.
LAPACK_RECORDS = {
    "lqr": "LAPACK_REGENERATION",
    "lqrP": "LAPACK_REGENERATION",
    "kalA": "LAPACK_REGENERATION",
    "kalB": "LAPACK_REGENERATION",
    "kalK": "KALMAN_REGENERATION",
}
#: Records that start the next robot or law: the cases after them no longer use a LAPACK record.
NEW_SETUP_RECORDS = {"robot", "lfb", "lfbr"}


def close(got, want, cond, tol) -> bool:
    """``got`` within ``tol`` of ``want`` scaled by the condition estimate ``cond``, which
    must be finite (an infinite one would accept anything)."""
    assert math.isfinite(cond), "an infinite condition estimate checks nothing"
    got, want = float(got), float(want)
    if math.isnan(want):
        return math.isnan(got)
    if math.isinf(want):
        return got == want
    return abs(got - want) <= tol * max(1.0, cond) * max(1.0, abs(want))


def drift(name: str, committed: str, fresh: str) -> list[str]:
    """What of a fresh regeneration of vector file ``name`` moved past its tolerance: records
    of a ``case`` with an unbounded condition bit for bit, LAPACK's records at their
    tolerance relative to their largest entry, every other number at SAME_FORMULA scaled by
    the case's condition estimate."""
    tol = _tolerances()
    old, new = parse(committed), parse(fresh)
    if len(old) != len(new):
        return [f"{name}: {len(old)} records, regenerated {len(new)}"]
    problems = []
    after_lapack = False  # the cases that follow were computed with a LAPACK record's numbers
    for (k1, v1), (k2, v2) in zip(old, new, strict=True):
        if k1 != k2 or len(v1) != len(v2):
            problems.append(f"{name}: record {k1} ({len(v1)}) became {k2} ({len(v2)})")
            continue
        after_lapack = k1 in LAPACK_RECORDS or (after_lapack and k1 not in NEW_SETUP_RECORDS)
        cond = v1[-1] if k1 == "case" and not name.endswith("rollout.txt") else 1.0
        if not math.isfinite(cond):
            bad = [] if str(v1) == str(v2) else list(range(len(v1)))
        elif k1 in LAPACK_RECORDS:
            bound = getattr(tol, LAPACK_RECORDS[k1]) * max(abs(v) for v in v1)
            bad = [i for i, (a, b) in enumerate(zip(v1, v2, strict=True)) if abs(a - b) > bound]
        else:
            each = tol.LAPACK_REGENERATION if after_lapack else tol.SAME_FORMULA
            pairs = enumerate(zip(v1, v2, strict=True))
            bad = [i for i, (a, b) in pairs if not close(b, a, cond, each)]
        if bad:
            problems.append(f"{name}: {k1} {v1} drifted at columns {bad}: {v2}")
    return problems


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--check", action="store_true", help="compare a fresh regeneration with the committed files"
    )
    parser.add_argument("--out", type=Path, default=OUT, help="folder (default tests/vectors)")
    args = parser.parse_args(argv)
    files = build()
    if args.check:
        problems = [
            problem
            for name, text in files.items()
            for problem in (
                drift(name, (args.out / name).read_text(), text)
                if (args.out / name).is_file()
                else [f"{name}: missing"]
            )
        ]
        for problem in problems:
            print(problem, file=sys.stderr)
        if problems:
            print("vectors drifted from a fresh regeneration: run tools/gen_vectors.py")
            return 1
        print(f"vectors up to date ({len(files)} files, LAPACK's records to their tolerance)")
        return 0
    args.out.mkdir(parents=True, exist_ok=True)
    for name, text in files.items():
        (args.out / name).write_text(text)
        print(f"wrote {args.out / name} ({text.count(chr(10) + 'case')} cases)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
