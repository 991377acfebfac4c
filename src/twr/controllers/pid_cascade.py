"""The hobbyists' cascade: a pitch PID inside a speed PI, sampled, with anti-windup, tuned by
a rule from the upright linearisation (:mod:`.linear_model`).

Law, at each sample k (period h)::

    e_v      = xdot - xdot_ref                                    speed error, m/s
    theta_r  = clip(-(kpv e_v + kiv I_v), -tilt_limit, tilt_limit)  tilt command, rad
    T        = clip(-(kp theta + kd thetadot + ki I_th), -T_max, T_max)          N m
    I_th    += h (theta - theta_r)   unless T is clipped and the step pushes it further out
    I_v     += h e_v                 unless theta_r is clipped the same way, or T is clipped

The pitch loop is an I-PD (set-point weights 0 on P and D, Astrom and Hagglund, Advanced PID
Control, 2006): the tilt command enters through the integral only. With the
command on P the speed error reaches the torque through kp at once, and b_v kp kpv, a positive
loop through the wheels, is faster than the pitch loop (54 1/s for the paper's robot): the
textbook PID cascade of this rule is unstable on both presets and plants, the I-PD is not
(tests/test_entrant_rules.py).

Rule:

- inner loop: the pitch subsystem thetaddot = a theta + b T closed by the I-PD has the
  characteristic polynomial s^3 + b kd s^2 + (b kp - a) s + b ki; it is put at the triple pole
  -w, w = ratio p (ratio = 2 by default: at least twice the unstable pole p, Astrom and
  Murray, Feedback Systems, ch. 11): kd = 3 w / b, kp = (3 w^2 + a) / b, ki = w^3 / b;
- outer loop: with the pitch following its command, xddot = g_eff theta_r on the slow model;
  the PI puts s^2 + g_eff kpv s + g_eff kiv at the double pole -w_v, kpv = 2 w_v / g_eff,
  kiv = w_v^2 / g_eff, with w_v = min(w, z) / separation (separation = 5): bandwidth
  separation from the inner loop and a fifth of the right-half-plane zero z of the speed
  response (Skogestad and Postlethwaite, Multivariable Feedback Control, 2005, ch. 5:
  a real RHP zero z bounds the bandwidth below about z/2).

The step is a pure function of (state, memory, constants) (:func:`cascade_step`), for a C
twin; the integrators are forward Euler at the sample period h, the state's theta and
thetadot are the gyro's (no differentiation).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from twr.controllers.base import ControlOutput, ControlStatus, nonfinite_guard
from twr.controllers.linear_model import upright_model
from twr.controllers.sampled import DEFAULT_CONTROL_PERIOD, SampledMemory, control_period
from twr.params import RobotParams, finite_real
from twr.plants import Plant, get_plant
from twr.plants.model import THETA, THETADOT, XDOT

__all__ = [
    "CascadeGains",
    "design_cascade_gains",
    "cascade_step",
    "PIDCascadeController",
    "design_pid_cascade",
    "DEFAULT_TILT_LIMIT",
]

#: Largest tilt command of the speed loop, rad (15 degrees).
DEFAULT_TILT_LIMIT = math.radians(15.0)

REFERENCE = (
    "Astrom and Hagglund, Advanced PID Control (ISA, 2006): I-PD set-point weighting and "
    "anti-windup by conditional integration; Skogestad and Postlethwaite, Multivariable "
    "Feedback Control (2005), ch. 5: bandwidth below a right-half-plane zero"
)


@dataclass(frozen=True)
class CascadeGains:
    """The cascade's constants (SI).

    kp, ki, kd : pitch loop, N m/rad, N m/(rad s), N m s/rad (negative where b < 0)
    kpv, kiv : speed loop, rad per m/s and rad per m
    period : sample period h, s
    tilt_limit : largest tilt command, rad
    torque_limit : the actuator's limit the anti-windup knows, N m (inf for none)
    inner_rate, outer_rate : the rule's w and w_v, 1/s
    """

    kp: float
    ki: float
    kd: float
    kpv: float
    kiv: float
    period: float
    tilt_limit: float
    torque_limit: float
    inner_rate: float
    outer_rate: float


def design_cascade_gains(
    params: RobotParams,
    plant: str | Plant = "paper",
    *,
    ratio: float = 2.0,
    separation: float = 5.0,
    period: float = DEFAULT_CONTROL_PERIOD,
    tilt_limit: float = DEFAULT_TILT_LIMIT,
    torque_limit: float | None = None,
) -> CascadeGains:
    """The rule of the module for ``plant``'s linearisation."""
    ratio = finite_real(ratio, "ratio", positive=True)
    separation = finite_real(separation, "separation", positive=True)
    tilt_limit = finite_real(tilt_limit, "tilt_limit", "rad", positive=True)
    limit = math.inf
    if torque_limit is not None:
        limit = finite_real(torque_limit, "torque_limit", "N m", positive=True)
    model = upright_model(params, plant)
    a, b = model.a, model.b
    w = ratio * model.unstable_pole
    wv = min(w, model.speed_zero) / separation
    return CascadeGains(
        kp=(3.0 * w * w + a) / b,
        ki=w**3 / b,
        kd=3.0 * w / b,
        kpv=2.0 * wv / model.g_eff,
        kiv=wv * wv / model.g_eff,
        period=control_period(period),
        tilt_limit=tilt_limit,
        torque_limit=limit,
        inner_rate=w,
        outer_rate=wv,
    )


def cascade_step(state, speed_ref: float, memory, gains: CascadeGains):
    """One sample of the cascade: (torque N m, the next memory (..., 2) = (I_v m, I_th rad s))
    from the state (..., 4) and the memory (..., 2). Pure."""
    state = np.asarray(state, dtype=float)
    i_v, i_th = memory[..., 0], memory[..., 1]
    e_v = state[..., XDOT] - speed_ref
    theta, rate = state[..., THETA], state[..., THETADOT]
    tilt_free = -(gains.kpv * e_v + gains.kiv * i_v)
    tilt = np.clip(tilt_free, -gains.tilt_limit, gains.tilt_limit)
    torque_free = -(gains.kp * theta + gains.kd * rate + gains.ki * i_th)
    torque = np.clip(torque_free, -gains.torque_limit, gains.torque_limit)
    h = gains.period
    e_th = theta - tilt
    # conditional integration: an integrator holds while its output is clipped and the step
    # would push it further out (the torque moves by -ki h e_th, the tilt by -kiv h e_v)
    torque_out = (torque != torque_free) & (np.sign(-gains.ki * e_th) == np.sign(torque_free))
    tilt_out = (tilt != tilt_free) & (np.sign(-gains.kiv * e_v) == np.sign(tilt_free))
    next_i_th = np.where(torque_out, i_th, i_th + h * e_th)
    next_i_v = np.where(tilt_out | (torque != torque_free), i_v, i_v + h * e_v)
    return torque, np.stack([next_i_v, next_i_th], axis=-1)


class PIDCascadeController:
    """The cascade as a sampled controller: one :func:`cascade_step` per call, so it runs at
    ``control_period`` (its ``gains.period``) and is ``reset()`` before each run
    (:mod:`.sampled`)."""

    def __init__(self, params: RobotParams, gains: CascadeGains, *, plant="paper") -> None:
        self.params, self.gains = params, gains
        self.plant = get_plant(plant)
        self.name = "PID cascade"
        self.control_period = gains.period
        self.memory = SampledMemory(2)

    def reset(self) -> None:
        """Zero the integrators."""
        self.memory.reset()

    def describe(self) -> dict:
        """The rule, its reference and the gains."""
        limit = self.gains.torque_limit
        return {
            "law": "pitch I-PD inside a speed PI, sampled, conditional-integration anti-windup",
            "rule": (
                "pitch loop at the triple pole -w, w = ratio x the unstable pole; speed loop "
                "at the double pole -min(w, z)/separation on the slow model (z: the speed "
                "response's RHP zero)"
            ),
            "reference": REFERENCE,
            "plant": self.plant.name,
            **{k: float(v) for k, v in asdict(self.gains).items()},
            # JSON has no infinity: no limit is None
            "torque_limit": None if math.isinf(limit) else limit,
        }

    def __call__(self, state, speed_ref: float = 0.0) -> ControlOutput:
        state = np.asarray(state, dtype=float)
        memory = self.memory.current(state.shape[:-1])
        with np.errstate(invalid="ignore", over="ignore"):
            torque, after = cascade_step(state, speed_ref, memory, self.gains)
        finite = np.all(np.isfinite(state), axis=-1, keepdims=True)
        self.memory.values = np.where(finite, after, memory)  # a bad sample leaves it be
        status = np.full(torque.shape, ControlStatus.OK, dtype=np.int8)
        torque, status = nonfinite_guard(state, torque, status)
        return ControlOutput(torque=torque, status=status.astype(np.int8))

    def lyapunov(self, state, speed_ref: float = 0.0):
        """No Lyapunov function: NaN."""
        return np.full(np.shape(state)[:-1], np.nan)


def design_pid_cascade(
    params: RobotParams, plant: str | Plant = "paper", **options
) -> PIDCascadeController:
    """The PID-cascade entrant (options: those of :func:`design_cascade_gains`)."""
    return PIDCascadeController(params, design_cascade_gains(params, plant, **options), plant=plant)
