"""Wheel-floor contact of the turning plant (:mod:`twr.plants.turning`): each wheel's normal
force, traction and side force, the friction they demand, lift-off of the inner wheel, and
the steady turn at speed V and yaw rate W (docs/turning.md, "Contact").

Forces from the floor on each wheel, in the heading frame (forward, left, up), with
c = cos theta, s = sin theta and the body's centre-of-mass acceleration::

    a_f   = vdot + l c thetaddot - l s (thetadot^2 + psidot^2)               forward
    a_lat = v psidot + 2 l c thetadot psidot + l s psiddot                  left (centripetal)
    a_z   = -l (s thetaddot + c thetadot^2)                                  up

- traction, from each wheel's spin: F_L = (tau_L - (I/2) (vdot - d psiddot) / r) / r and
  F_R = (tau_R - (I/2) (vdot + d psiddot) / r) / r (their sum is (M + m) vdot + M (a_f - vdot));
- side force, both wheels: S = M a_lat + m v psidot (the lateral momentum balance);
- normal force, both wheels: N_L + N_R = (M + m) g + M a_z;
- roll moment about the forward axis through the axle midpoint::

      d (N_L - N_R) + r S = -M l c a_lat + H_f - I v psidot / r
      H_f = -Ip psidot thetadot - (Ixx - Izz) (psidot thetadot cos 2theta + psiddot s c)

  (H_f the rate of the body's angular momentum about its centre along the forward axis,
  -I v psidot / r the wheels' gyroscopic moment).

The rigid model fixes the side forces' sum only; each wheel's share is taken in proportion to
its normal force, the split that needs the least friction (each wheel then needs |S| / (N_L +
N_R), any other split more on one wheel): the side-friction demands are a lower bound.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from twr.params import RobotParams, finite_real, real_values
from twr.plants import turning
from twr.plants.turning import PSIDOT, THETA, THETADOT, V, turning_states

__all__ = [
    "WheelForces",
    "wheel_forces",
    "friction_demands",
    "contact_summary",
    "liftoff_turn_rate",
    "steady_turn_pitches",
    "SteadyTurn",
    "steady_turn",
]


@dataclass(frozen=True)
class WheelForces:
    """Floor forces on each wheel (N): traction (+ forward), side (+ to the left), normal
    (+ up); arrays over the states they were computed at."""

    traction_left: np.ndarray
    traction_right: np.ndarray
    side_left: np.ndarray
    side_right: np.ndarray
    normal_left: np.ndarray
    normal_right: np.ndarray

    @property
    def side_total(self) -> np.ndarray:
        """S = S_L + S_R (N), what the lateral momentum balance fixes."""
        return self.side_left + self.side_right

    @property
    def normal_total(self) -> np.ndarray:
        """N_L + N_R (N)."""
        return self.normal_left + self.normal_right


def wheel_forces(params: RobotParams, state, tau_L, tau_R, accelerations=None) -> WheelForces:
    """Each wheel's floor forces (N) at the turning plant's states (..., 6 or 8) under the motor
    torques ``tau_L``, ``tau_R`` (N m), the accelerations (vdot, thetaddot, psiddot) from
    :func:`turning.accelerations`, or those given (a caller that has them already)."""
    params.require_turning("the turning contact forces")
    state = turning_states(state, "state")
    real_values(tau_L, "tau_L")
    real_values(tau_R, "tau_R")
    if accelerations is None:
        accelerations = turning.accelerations(params, state, tau_L, tau_R)
    vdot, thdd, psidd = accelerations
    v, th, thd, psid = state[..., V], state[..., THETA], state[..., THETADOT], state[..., PSIDOT]
    M, m, I, Ip, l, r, g, d = (
        getattr(params, k) for k in ("M", "m", "I", "Ip", "l", "r", "g", "d")
    )
    s, c = np.sin(th), np.cos(th)
    a_lat = v * psid + 2.0 * l * c * thd * psid + l * s * psidd
    a_z = -l * (s * thdd + c * thd * thd)
    side = M * a_lat + m * v * psid
    normal = (M + m) * g + M * a_z
    h_f = -Ip * psid * thd - (params.Ixx - params.Izz) * (
        psid * thd * np.cos(2.0 * th) + psidd * s * c
    )
    difference = (-M * l * c * a_lat + h_f - I * v * psid / r - r * side) / d
    n_left, n_right = 0.5 * (normal + difference), 0.5 * (normal - difference)
    # the side force split in proportion to the normal forces (the least friction)
    with np.errstate(divide="ignore", invalid="ignore"):
        share = np.where(normal != 0.0, n_left / np.where(normal != 0.0, normal, 1.0), 0.5)
    traction_left = (tau_L - 0.5 * I * (vdot - d * psidd) / r) / r
    traction_right = (tau_R - 0.5 * I * (vdot + d * psidd) / r) / r
    arrays = (traction_left, traction_right, share * side, (1.0 - share) * side, n_left, n_right)
    return WheelForces(*np.broadcast_arrays(*(np.asarray(a, dtype=float) for a in arrays)))


def _ratio(num, den):
    num, den = np.asarray(num, dtype=float), np.asarray(den, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(den > 0.0, np.abs(num) / np.where(den > 0.0, den, 1.0), np.inf)


def friction_demands(forces: WheelForces) -> dict[str, np.ndarray]:
    """The friction coefficients the no-slip, no-side-slip motion needs (inf where a wheel's
    normal force is <= 0: it has lifted off): ``side`` |S| / (N_L + N_R), each wheel's
    ``traction_left/right`` |F| / N and ``total_left/right`` sqrt(F^2 + S_i^2) / N (the
    friction cone of that wheel)."""
    return {
        "side": _ratio(forces.side_total, forces.normal_total),
        "traction_left": _ratio(forces.traction_left, forces.normal_left),
        "traction_right": _ratio(forces.traction_right, forces.normal_right),
        "total_left": _ratio(np.hypot(forces.traction_left, forces.side_left), forces.normal_left),
        "total_right": _ratio(
            np.hypot(forces.traction_right, forces.side_right), forces.normal_right
        ),
    }


def contact_summary(params: RobotParams, t, states, tau_L, tau_R) -> dict:
    """The contact metrics of a run of the turning plant (``t`` (n,) s, ``states`` (n, 6 or 8),
    ``tau_L``, ``tau_R`` (n,) N m), over its finite samples: each wheel's smallest normal force
    (N), ``lifted_off`` (a wheel's normal force <= 0 at some sample) and ``liftoff_time_s``
    (the first such sample, NaN when both stay down), the peak side-friction demand and the
    peak of either wheel's total friction demand (inf once a wheel has lifted off)."""
    states = turning_states(states, "states")
    for name, values in (("t", t), ("tau_L", tau_L), ("tau_R", tau_R)):
        real_values(values, name)
    ok = np.all(np.isfinite(states), axis=-1)
    forces = wheel_forces(params, states, np.asarray(tau_L, float), np.asarray(tau_R, float))
    demand = friction_demands(forces)
    down = np.minimum(forces.normal_left, forces.normal_right)
    hits = np.nonzero(ok & (down <= 0.0))[0]

    def extreme(values, pick):
        return float(pick(values[ok])) if np.any(ok) else math.nan

    return {
        "min_normal_force_left_N": extreme(forces.normal_left, np.min),
        "min_normal_force_right_N": extreme(forces.normal_right, np.min),
        "lifted_off": bool(hits.size),
        "liftoff_time_s": float(np.asarray(t, dtype=float)[hits[0]]) if hits.size else math.nan,
        "peak_side_friction_demand": extreme(demand["side"], np.max),
        "peak_friction_demand": extreme(
            np.maximum(demand["total_left"], demand["total_right"]), np.max
        ),
    }


def _roll_lever(params: RobotParams) -> float:
    """(M + m) r + M l + I / r (kg m): the roll moment of an upright steady turn per unit of
    centripetal acceleration V W (the body's and wheels' heights, the wheels' gyroscope)."""
    return (params.M + params.m) * params.r + params.M * params.l + params.I / params.r


def liftoff_turn_rate(params: RobotParams, speed: float) -> float:
    """The yaw rate (rad/s, > 0) at which the inner wheel of an upright steady turn at
    ``speed`` (m/s) lifts off: |V| W = (M + m) g d / ((M + m) r + M l + I/r); inf at V = 0
    (turning on the spot moves the centre of mass on no circle)."""
    params.require_turning("the lift-off turn rate")
    speed = finite_real(speed, "speed", "m/s")
    if speed == 0.0:
        return math.inf
    return (params.M + params.m) * params.g * params.d / (_roll_lever(params) * abs(speed))


def steady_turn_pitches(params: RobotParams, yaw_rate: float) -> tuple[float, ...]:
    """Every pitch (rad, in (-90, 90) deg) at which the body rests in a steady turn at the yaw
    rate ``yaw_rate`` (rad/s), any speed.

    With vdot = thetadot = thetaddot = psiddot = 0, eq. T1 needs T = -r M l s W^2, and eq. T2
    then reads s [(M l^2 + Ixx - Izz) c W^2 + M l (g + r W^2)] = 0: the upright (s = 0) always,
    and cos theta = -M l (g + r W^2) / ((M l^2 + Ixx - Izz) W^2) where that lies in (0, 1),
    which takes M l^2 + Ixx < Izz (a body wider in yaw than in roll and pitch); the upright
    comes first.
    """
    params.require_turning("the steady-turn pitch")
    yaw_rate = finite_real(yaw_rate, "yaw_rate", "rad/s")
    M, l, r, g = params.M, params.l, params.r, params.g
    k = M * l * l + params.Ixx - params.Izz
    pitches = [0.0]
    if yaw_rate != 0.0 and k != 0.0:
        c = -M * l * (g / (yaw_rate * yaw_rate) + r) / k  # a huge rate: inf, not OverflowError
        if 0.0 < c < 1.0:
            pitches += [math.acos(c), -math.acos(c)]
    return tuple(pitches)


@dataclass(frozen=True)
class SteadyTurn:
    """A steady turn at ``speed_m_s`` and ``yaw_rate_rad_s`` on the upright branch (SI units;
    "inner" is the wheel on the side of the turn's centre, the left for V W > 0)."""

    speed_m_s: float
    yaw_rate_rad_s: float
    pitch_rad: float
    radius_m: float
    inner_wheel: str
    tau_left_Nm: float
    tau_right_Nm: float
    normal_force_inner_N: float
    normal_force_outer_N: float
    traction_inner_N: float
    traction_outer_N: float
    side_force_N: float
    side_friction_demand: float
    traction_demand_inner: float
    traction_demand_outer: float
    friction_demand_inner: float
    friction_demand_outer: float
    liftoff_turn_rate_rad_s: float

    def to_dict(self) -> dict:
        """The fields by name (``twr contact --json``)."""
        return asdict(self)


def steady_turn(params: RobotParams, speed: float, yaw_rate: float) -> SteadyTurn:
    """The steady turn at ``speed`` (m/s) and ``yaw_rate`` (rad/s): its pitch (the upright
    branch of :func:`steady_turn_pitches`), the motor torques that hold it (from eqs. T1-T3
    with every acceleration zero), each wheel's forces and the friction they need.

    Raises
    ------
    ValueError
        For a speed or yaw rate that is not finite, or a yaw rate at or past the lift-off rate
        (:func:`liftoff_turn_rate`), where the inner wheel leaves the floor and the model's
        answer does not exist; the message names the range.
    """
    params.require_turning("the steady turn")
    speed = finite_real(speed, "speed", "m/s")
    yaw_rate = finite_real(yaw_rate, "yaw_rate", "rad/s")
    limit = liftoff_turn_rate(params, speed)
    if not abs(yaw_rate) < limit:
        raise ValueError(
            f"yaw_rate must be in ({-limit:.6g}, {limit:.6g}) rad/s at speed {speed:g} m/s "
            f"(the inner wheel lifts off at {limit:.6g} rad/s); got {yaw_rate:g}"
        )
    theta = steady_turn_pitches(params, yaw_rate)[0]
    s = math.sin(theta)
    M, l, r, d = params.M, params.l, params.r, params.d
    total = -r * M * l * s * yaw_rate**2  # T1 with every acceleration zero
    # T3 with psiddot = 0: d Delta / r = 2 k s c thetadot psidot + M l s v psidot, thetadot = 0
    delta = r * M * l * s * speed * yaw_rate / d
    # (+ 0.0: a zero torque is 0, not -0)
    tau_l, tau_r = 0.5 * (total - delta) + 0.0, 0.5 * (total + delta) + 0.0
    state = np.array([0.0, speed, theta, 0.0, 0.0, yaw_rate])
    forces = wheel_forces(params, state, tau_l, tau_r)
    demand = friction_demands(forces)
    left_inner = speed * yaw_rate > 0.0 or (speed * yaw_rate == 0.0 and yaw_rate >= 0.0)
    inner, outer = ("left", "right") if left_inner else ("right", "left")
    return SteadyTurn(
        speed_m_s=float(speed),
        yaw_rate_rad_s=float(yaw_rate),
        pitch_rad=theta,
        radius_m=abs(speed / yaw_rate) if yaw_rate != 0.0 else math.inf,
        inner_wheel=inner,
        tau_left_Nm=tau_l,
        tau_right_Nm=tau_r,
        normal_force_inner_N=float(getattr(forces, f"normal_{inner}")),
        normal_force_outer_N=float(getattr(forces, f"normal_{outer}")),
        traction_inner_N=float(getattr(forces, f"traction_{inner}")) + 0.0,
        traction_outer_N=float(getattr(forces, f"traction_{outer}")) + 0.0,
        side_force_N=float(forces.side_total),
        side_friction_demand=float(demand["side"]),
        traction_demand_inner=float(demand[f"traction_{inner}"]),
        traction_demand_outer=float(demand[f"traction_{outer}"]),
        friction_demand_inner=float(demand[f"total_{inner}"]),
        friction_demand_outer=float(demand[f"total_{outer}"]),
        liftoff_turn_rate_rad_s=limit,
    )
