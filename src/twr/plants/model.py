"""Planar dynamics of the two-wheeled robot: eqs. 1-2, their normalisation, the PFL and the
linearisation at the upright; with ``plant="reaction"`` the same for the reaction plant
(the motor between body and wheels, :mod:`twr.plants.reaction`).

State layout (declared here once; every module uses these names)

=====  ========  =======================================  ======  ===========================
index  symbol    meaning                                  unit    sign
=====  ========  =======================================  ======  ===========================
0      x         wheel travel (axle position)             m       + forward
1      xdot      wheel (axle) speed                       m/s     + forward
2      theta     body pitch from the upright              rad     0 upright, + leaning forward
3      thetadot  body pitch rate                          rad/s   + tilting forward
=====  ========  =======================================  ======  ===========================

Forward means the direction in which a positive wheel torque ``T`` (N m, total of both
wheels) drives the axle. With this convention theta = 0 is the upright, *unstable*
equilibrium (the paper's remark that it is stable contradicts its own eqs. 1 and 3).

The normalised state uses the same layout with q = x / l, q' = dq/dtau, theta, theta' =
dtheta/dtau, where tau = t sqrt(g / l) and u = T / (M g r) (derivation section 2).

All functions are vectorised: states are arrays whose last axis has length 4, inputs
broadcast against the leading axes.
"""

from __future__ import annotations

import numpy as np

from twr.params import RobotParams, check_reals, real_array
from twr.plants import Plant, get_plant
from twr.plants.layout import STATE_NAMES, STATE_SIZE, STATE_UNITS, THETA, THETADOT, XDOT, X
from twr.plants.paper import accelerations, pfl_accelerations, pfl_input  # the paper's eqs. 1-8

__all__ = [
    "X",
    "XDOT",
    "THETA",
    "THETADOT",
    "STATE_SIZE",
    "STATE_NAMES",
    "STATE_UNITS",
    "dynamics",
    "accelerations",
    "normalised_dynamics",
    "pfl_input",
    "pfl_accelerations",
    "linearise",
    "energy",
    "power",
    "to_normalised_state",
    "to_physical_state",
    "to_normalised_input",
    "to_physical_input",
    "to_normalised_speed",
    "holding_torque",
]


def dynamics(
    params: RobotParams, state: np.ndarray, torque: np.ndarray, plant: str | Plant = "paper"
) -> np.ndarray:
    """Time derivative of the physical state (units of the state layout per second).

    Parameters
    ----------
    params : RobotParams
    state : array (..., 4)
        Physical state (x m, xdot m/s, theta rad, thetadot rad/s).
    torque : array (...)
        Total wheel torque T, N m.
    plant : str or Plant
        The plant model or its name in :data:`twr.plants.PLANTS` (default: the paper's eqs.
        1-2).
    """
    state = real_array(state, "state", last=4, finite=False, symbolic=True)
    check_reals(torque=torque)
    state = np.asarray(state, dtype=float)
    xddot, thetaddot = get_plant(plant).accelerations(
        params, state[..., THETA], state[..., THETADOT], torque
    )
    return np.stack([state[..., XDOT], xddot, state[..., THETADOT], thetaddot], axis=-1)


def normalised_dynamics(
    params: RobotParams, nstate: np.ndarray, u: np.ndarray, plant: str | Plant = "paper"
) -> np.ndarray:
    """Derivative with respect to tau of the normalised state (q, q', theta, theta'), eqs. 3-4
    (eq. 3r on the reaction plant); a plant without a normalised form is refused by name."""
    nstate = real_array(nstate, "nstate", last=4, finite=False, symbolic=True)
    check_reals(u=u)
    nstate = np.asarray(nstate, dtype=float)
    thp = nstate[..., THETADOT]
    qpp, thpp = get_plant(plant).normalised_accelerations(params, nstate[..., THETA], thp, u)
    return np.stack([nstate[..., XDOT], qpp, thp, thpp], axis=-1)


def linearise(params: RobotParams, plant: str | Plant = "paper") -> tuple[np.ndarray, np.ndarray]:
    """Jacobians (A, B) of :func:`dynamics` at the upright, state = 0, T = 0.

    Returns A (4x4, per second) and B (4x1, state units per second per N m) for
    d(state)/dt = A state + B T. A is the same for both plants (they coincide at T = 0); on
    the reaction plant B gains the column of the body's -T. A plant without a linearisation
    is refused by name.
    """
    return get_plant(plant).linearise(params)


def energy(params: RobotParams, state: np.ndarray) -> np.ndarray:
    """Total mechanical energy (J) of body and wheels, potential zero at the axle height.

    Kinetic: 1/2 (M + m + I/r^2) xdot^2 + M l cos(theta) xdot thetadot
    + 1/2 (M l^2 + Ip) thetadot^2; potential: M g l cos(theta). Its rate of change is
    T xdot / r, the power of the wheel torque, so it is conserved when T = 0.
    """
    state = real_array(state, "state", last=4, finite=False, symbolic=True)
    M, m, I, Ip, l, r, g = params.M, params.m, params.I, params.Ip, params.l, params.r, params.g
    state = np.asarray(state, dtype=float)
    xd, th, thd = state[..., XDOT], state[..., THETA], state[..., THETADOT]
    kinetic = (
        0.5 * (M + m + I / r**2) * xd**2
        + M * l * np.cos(th) * xd * thd
        + 0.5 * (M * l * l + Ip) * thd**2
    )
    return kinetic + M * g * l * np.cos(th)


def power(
    params: RobotParams, state: np.ndarray, torque, plant: str | Plant = "paper"
) -> np.ndarray:
    """Mechanical power (W) the torque puts in, the rate of change of :func:`energy`: T xdot / r
    on the paper's plant; T (xdot/r - thetadot) on the reaction plant, where the motor turns
    the wheels relative to the body."""
    state = real_array(state, "state", last=4, finite=False, symbolic=True)
    check_reals(torque=torque)
    state = np.asarray(state, dtype=float)
    return get_plant(plant).power(params, state[..., XDOT], state[..., THETADOT], torque)


def _state_scales(params: RobotParams) -> np.ndarray:
    """Physical units per normalised unit for each state component."""
    return np.array([params.l, params.speed_scale, 1.0, 1.0 / params.time_scale])


def to_normalised_state(params: RobotParams, state: np.ndarray) -> np.ndarray:
    """(x, xdot, theta, thetadot) -> (q, q', theta, theta'): q = x/l, q' = xdot/sqrt(g l),
    theta' = thetadot sqrt(l/g)."""
    state = real_array(state, "state", last=4, finite=False, symbolic=True)
    return np.asarray(state, dtype=float) / _state_scales(params)


def to_physical_state(params: RobotParams, nstate: np.ndarray) -> np.ndarray:
    """Inverse of :func:`to_normalised_state`."""
    nstate = real_array(nstate, "nstate", last=4, finite=False, symbolic=True)
    return np.asarray(nstate, dtype=float) * _state_scales(params)


def to_normalised_input(params: RobotParams, torque):
    """u = T / (M g r), from N m."""
    check_reals(torque=torque)
    return np.asarray(torque, dtype=float) / params.torque_scale


def to_physical_input(params: RobotParams, u):
    """T = u M g r, in N m."""
    check_reals(u=u)
    return np.asarray(u, dtype=float) * params.torque_scale


def to_normalised_speed(params: RobotParams, speed) -> float:
    """q'_ref = speed / sqrt(g l), from m/s."""
    check_reals(speed=speed)
    return speed / params.speed_scale


def holding_torque(params: RobotParams, theta, plant: str | Plant = "paper"):
    """Torque (N m) that holds the body still at a constant tilt ``theta`` (rad):
    (r(M+m) + I/r) g tan(theta) on the paper's plant (:func:`twr.plants.paper.holding_torque`),
    :func:`twr.plants.reaction.holding_torque` on the reaction plant."""
    check_reals(theta=theta)
    return get_plant(plant).holding_torque(params, theta)
