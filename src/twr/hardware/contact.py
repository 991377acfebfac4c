"""Wheel-ground contact of the no-slip model: traction and normal force along a trajectory,
the friction it demands, lift-off, and the controller-independent lower bound on the friction
coefficient needed to turn the robot back from a tilt at rest (docs/reaction-plant.md, 7).

Forces on the wheels from the floor (both wheels together), from the momentum balance of the
whole robot (the motor torque is internal on the reaction plant, a pure torque on the paper's)::

    F_t = (M + m) xddot + M l (c thetaddot - s thetadot^2)         N, + forward
    F_n = (M + m) g - M l (s thetaddot + c thetadot^2)             N, + up

The no-slip model holds while |F_t| <= mu F_n; it is void once F_n <= 0 (lift-off).
"""

from __future__ import annotations

import math

import numpy as np

from twr.params import RobotParams, finite_real, real_array, real_values, whole_number
from twr.plants import Plant, get_plant, model
from twr.plants.model import THETA, THETADOT

__all__ = [
    "accelerations_of",
    "contact_forces",
    "wheel_traction",
    "friction_demand",
    "peak_friction_demand",
    "min_normal_force_N",
    "liftoff_index",
    "contact_summary",
    "mu_lower_bound",
    "mu_lower_bound_search",
]


def accelerations_of(plant: str | Plant):
    """``accelerations(params, theta, thetadot, torque) -> (xddot, thetaddot)`` of a plant
    (:func:`twr.plants.get_plant`)."""
    return get_plant(plant).accelerations


def contact_forces(params: RobotParams, state, torque, plant: str | Plant = "paper"):
    """(F_t, F_n) in N at physical states (..., 4) under total torque ``torque`` (N m).

    On a plant on a slope (:mod:`twr.plants.slope`) they are along and normal to the floor:
    the body's angle to the floor's normal is theta + slope, and gravity has the components
    g sin(slope) down the floor and g cos(slope) into it."""
    state = real_array(state, "state", last=4, finite=False)
    real_values(torque, "torque")
    th, thd = state[..., THETA], state[..., THETADOT]
    plant = get_plant(plant)
    xdd, thdd = plant.accelerations(params, th, thd, torque)
    M, m, l, g = params.M, params.m, params.l, params.g
    slope = plant.slope
    s, c = np.sin(th + slope), np.cos(th + slope)
    f_t = (M + m) * xdd + M * l * (c * thdd - s * thd * thd) + (M + m) * g * math.sin(slope)
    f_n = (M + m) * g * math.cos(slope) - M * l * (s * thdd + c * thd * thd)
    return f_t, f_n


def wheel_traction(params: RobotParams, state, torque, plant: str | Plant = "paper"):
    """F_t (N) from the wheels' own rotation instead: I xddot / r^2 = T / r - F_t (the same
    on both plants, since the motor turns the wheels either way)."""
    state = real_array(state, "state", last=4, finite=False)
    real_values(torque, "torque")
    xdd, _ = accelerations_of(plant)(params, state[..., THETA], state[..., THETADOT], torque)
    return np.asarray(torque, dtype=float) / params.r - params.I * xdd / params.r**2


def friction_demand(f_t, f_n):
    """|F_t| / F_n, the friction coefficient the no-slip motion needs (inf where F_n <= 0)."""
    f_t, f_n = real_array(f_t, "f_t", finite=False), real_array(f_n, "f_n", finite=False)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(f_n > 0.0, np.abs(f_t) / np.where(f_n > 0.0, f_n, 1.0), np.inf)


def peak_friction_demand(
    params: RobotParams, states, torques, plant: str | Plant = "paper"
) -> float:
    """max |F_t|/F_n over the samples (finite ones only): the mu the run needs to stick."""
    _run(states, torques=torques)
    demand = friction_demand(*contact_forces(params, states, torques, plant))
    ok = np.all(np.isfinite(np.asarray(states, dtype=float)), axis=-1)
    return float(np.max(demand[ok])) if np.any(ok) else math.nan


def min_normal_force_N(params: RobotParams, states, torques, plant: str | Plant = "paper") -> float:
    """Smallest normal force (N) over the finite samples."""
    _run(states, torques=torques)
    _, f_n = contact_forces(params, states, torques, plant)
    ok = np.all(np.isfinite(np.asarray(states, dtype=float)), axis=-1)
    return float(np.min(f_n[ok])) if np.any(ok) else math.nan


def liftoff_index(params: RobotParams, states, torques, plant: str | Plant = "paper") -> int | None:
    """Index of the first sample with F_n <= 0 (the wheels leave the floor), or None."""
    _run(states, torques=torques)
    _, f_n = contact_forces(params, states, torques, plant)
    hits = np.nonzero(np.asarray(f_n) <= 0.0)[0]
    return int(hits[0]) if hits.size else None


def contact_summary(params: RobotParams, t, states, torques, plant: str | Plant = "paper") -> dict:
    """Forces along a run (``t`` s, ``states`` (n, 4), ``torques`` (n,) N m) and its contact
    metrics: ``peak_friction_demand``, ``min_normal_force_N``, ``lifted_off`` and
    ``liftoff_time_s`` (NaN when the wheels stay down)."""
    _run(states, torques=torques, t=t)
    f_t, f_n = contact_forces(params, states, torques, plant)
    i = liftoff_index(params, states, torques, plant)
    return {
        "traction_N": f_t,
        "normal_N": f_n,
        "peak_friction_demand": peak_friction_demand(params, states, torques, plant),
        "min_normal_force_N": min_normal_force_N(params, states, torques, plant),
        "lifted_off": i is not None,
        "liftoff_time_s": float(np.asarray(t)[i]) if i is not None else math.nan,
    }


def _run(states, **series) -> None:
    """The checks of a run's samples: (n, 4) states and one number per state of each series
    (torques, times), real numbers."""
    states = real_array(states, "states", last=4, finite=False)
    n = states.shape[:-1]
    for name, values in series.items():
        if real_array(values, name, finite=False).shape != n:
            raise ValueError(f"{name} must hold one number per state, shape {n}")


def _tilt(theta0) -> float:
    theta0 = finite_real(theta0, "theta0", "rad")
    if not abs(theta0) < math.pi / 2:
        raise ValueError(
            f"pitch0 must be in (-90, 90) degrees (theta0, rad); got {math.degrees(theta0):g}"
        )
    return theta0


def _affine_pieces(params: RobotParams, theta: float, plant: str | Plant):
    """At thetadot = 0 with thetaddot = -alpha: xddot = (M g l s + alpha J)/K, and
    F_t = A + B alpha, F_n = C + D alpha (docs/reaction-plant.md, 7)."""
    M, m, l, g = params.M, params.m, params.l, params.g
    s, c = math.sin(theta), math.cos(theta)
    J, K = get_plant(plant).rest_pieces(params, theta)
    A = (M + m) * M * g * l * s / K
    B = (M + m) * J / K - M * l * c
    return A, B, (M + m) * g, M * l * s


def mu_lower_bound(params: RobotParams, theta0: float, plant: str | Plant = "paper") -> float:
    """Smallest friction coefficient with which any controller can turn the robot back from
    the tilt ``theta0`` (rad, |theta0| < 90 deg) at rest, in closed form.

    At the largest tilt thetadot = 0 and thetaddot = -alpha <= 0; F_t and F_n are affine in
    alpha, and the infimum of |F_t|/F_n over alpha >= 0 is A/C (alpha = 0, the body held
    still) when B C >= A D, B/D (alpha -> inf) when 0 < B and B C < A D, and 0 when B <= 0.
    Paper plant: tan |theta0|. Reaction plant, when m M l^2 + (M+m) Ip >= M l c I/r:
    M l s / (r (M + m) + I/r + M l c).
    """
    theta0 = _tilt(theta0)
    A, B, C, D = _affine_pieces(params, abs(theta0), plant)
    if theta0 == 0.0:
        return 0.0
    if B <= 0.0:
        return 0.0
    return A / C if B * C >= A * D else B / D


#: Bounds of the brute-force search: torques within 1e6 holding torques, a grid of at most
#: 1e6 points, 20 zooms (each shrinks the grid n / 4 times; beyond, it is below rounding).
MAX_SPAN, MAX_GRID, MAX_ZOOMS = 1e6, 10**6, 20


def mu_lower_bound_search(
    params: RobotParams,
    theta0: float,
    plant: str | Plant = "paper",
    *,
    span: float = 100.0,
    n: int = 20_001,
    zooms: int = 3,
) -> float:
    """The same bound by brute force: |F_t|/F_n from :func:`contact_forces` at thetadot = 0 on
    a grid of n torques spanning +-``span`` holding torques, kept where theta0 * thetaddot <= 0,
    minimised, then the grid shrunk around the best torque ``zooms`` times (a check of
    :func:`mu_lower_bound`)."""
    theta0 = _tilt(theta0)
    span = finite_real(span, "span", positive=True, high=MAX_SPAN)
    n = whole_number(n, "n", low=3, high=MAX_GRID)
    zooms = whole_number(zooms, "zooms", high=MAX_ZOOMS)
    hold = abs(float(model.holding_torque(params, theta0))) + params.torque_scale
    low, high = -span * hold, span * hold
    state = np.array([0.0, 0.0, theta0, 0.0])
    best = math.inf
    for _ in range(zooms + 1):
        torques = np.linspace(low, high, n)
        _, thdd = accelerations_of(plant)(params, theta0, 0.0, torques)
        demand = friction_demand(*contact_forces(params, state, torques, plant))
        demand = np.where(np.sign(theta0) * thdd <= 0.0, demand, np.inf)
        i = int(np.argmin(demand))
        best = min(best, float(demand[i]))
        step = (high - low) / (n - 1)
        low, high = torques[i] - 2.0 * step, torques[i] + 2.0 * step
    return best
