"""The paper's plant: eqs. 1-2, a rigid body on a wheel axle driven by the total wheel torque.

The functions taking a body-torque weight (``solve``, ``linearisation``, ``normalised``,
``planar_power``) are the family of eqs. 1-2 with the body torque -eps T on eq. 1; the
reaction plant (:mod:`.reaction`) is the member eps = 1.
"""

from __future__ import annotations

import math

import numpy as np

from twr.params import RobotParams, check_reals, finite_real
from twr.plants.base import Plant
from twr.plants.layout import THETA, THETADOT, XDOT, X

__all__ = [
    "PLANT",
    "accelerations",
    "solve",
    "linearisation",
    "normalised",
    "planar_power",
    "pfl_input",
    "pfl_accelerations",
    "holding_torque",
]


def accelerations(
    params: RobotParams, theta: np.ndarray, thetadot: np.ndarray, torque: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Wheel and pitch accelerations (m/s^2, rad/s^2) from eqs. 1-2 solved for (xddot,
    thetaddot).

    Eqs. 1-2 as a linear system ``Mass @ [xddot, thetaddot] = rhs``::

        [ M l c             M l^2 + Ip ] [xddot]     [ M g l s                ]
        [ r(M+m) + I/r      M l r c    ] [thetaddot] = [ T + M l r s thetadot^2 ]

    with c = cos(theta), s = sin(theta), solved by Cramer's rule (the determinant is
    negative for every theta because the mass matrix of the Lagrangian is positive
    definite).
    """
    return solve(params, theta, thetadot, torque, 0.0)


def solve(params: RobotParams, theta, thetadot, torque, body_torque):
    """(xddot, thetaddot) of eqs. 1-2 with ``body_torque`` (N m) added to the right-hand side
    of eq. 1: 0 on the paper's plant, -T on the reaction plant (:mod:`.reaction`)."""
    check_reals(theta=theta, thetadot=thetadot, torque=torque, body_torque=body_torque)
    M, m, I, Ip, l, r, g = params.M, params.m, params.I, params.Ip, params.l, params.r, params.g
    s, c = np.sin(theta), np.cos(theta)
    a11 = M * l * c
    a12 = M * l * l + Ip
    a21 = r * (M + m) + I / r
    a22 = M * l * r * c
    b1 = M * g * l * s + body_torque
    b2 = torque + M * l * r * s * thetadot * thetadot
    det = a11 * a22 - a12 * a21
    xddot = (b1 * a22 - a12 * b2) / det
    thetaddot = (a11 * b2 - a21 * b1) / det
    return xddot, thetaddot


def linearisation(params: RobotParams, k: float) -> tuple[np.ndarray, np.ndarray]:
    """Jacobians (A, B) at the upright of eqs. 1-2 with the body torque -k T: A (4x4, per
    second) is the same for every k (the plants coincide at T = 0); B (4x1, state units per
    second per N m) gains the column of the body's -k T."""
    k = finite_real(k, "k", low=0.0, high=1.0)
    M, m, I, Ip, l, r, g = params.M, params.m, params.I, params.Ip, params.l, params.r, params.g
    a11, a12, a21, a22 = M * l, M * l * l + Ip, r * (M + m) + I / r, M * l * r
    det = a11 * a22 - a12 * a21
    A = np.zeros((4, 4))
    A[X, XDOT] = 1.0
    A[THETA, THETADOT] = 1.0
    A[XDOT, THETA] = M * g * l * a22 / det
    A[THETADOT, THETA] = -a21 * M * g * l / det
    B = np.zeros((4, 1))
    B[XDOT, 0] = (-a12 - k * a22) / det
    B[THETADOT, 0] = (a11 + k * a21) / det
    return A, B


def normalised(params: RobotParams, theta, thetap, u, rho: float):
    """(q'', theta'') of eqs. 3-4 with the body torque -rho u on eq. 3 (rho = 0 here, r/l on
    the reaction plant, eq. 3r)::

        [[c, 1+a], [1+delta+b, c]] @ [q'', theta''] = [s - rho u, u + s theta'^2]
    """
    check_reals(theta=theta, thetap=thetap, u=u)
    rho = finite_real(rho, "rho", low=0.0)
    a, e = params.a, 1.0 + params.delta + params.b
    s, c = np.sin(theta), np.cos(theta)
    det = c * c - (1.0 + a) * e
    rhs1 = s - rho * u
    rhs2 = u + s * thetap * thetap
    qpp = (rhs1 * c - (1.0 + a) * rhs2) / det
    thpp = (c * rhs2 - e * rhs1) / det
    return qpp, thpp


def planar_power(params: RobotParams, xdot, thetadot, torque, k: float):
    """Power (W) of the motor torque T: T (xdot/r - k thetadot), where k = 1 when the motor
    turns the wheels relative to the body."""
    check_reals(xdot=xdot, thetadot=thetadot, torque=torque)
    k = finite_real(k, "k", low=0.0, high=1.0)
    return torque * (xdot / params.r - k * thetadot)


def normalised_accelerations(params: RobotParams, theta, thetap, u):
    """(q'', theta'') of eqs. 3-4."""
    return normalised(params, theta, thetap, u, 0.0)


def linearise(params: RobotParams) -> tuple[np.ndarray, np.ndarray]:
    """(A, B) of eqs. 1-2 at the upright."""
    return linearisation(params, 0.0)


def power(params: RobotParams, xdot, thetadot, torque):
    """T xdot / r (W)."""
    return planar_power(params, xdot, thetadot, torque, 0.0)


def pfl_input(params: RobotParams, theta, thetap, v):
    """Normalised input u that makes q'' = v (eqs. 5-6 with q'' replaced by v).

    u = [1 + delta + b - cos^2(theta)/(1+a)] v + sin(theta) cos(theta)/(1+a) - theta'^2 sin(theta)

    The printed eq. 5 drops the 1/(1+a) of the middle term (see docs/errata.md).
    """
    check_reals(theta=theta, thetap=thetap, v=v)
    a, delta, b = params.a, params.delta, params.b
    s, c = np.sin(theta), np.cos(theta)
    return (1.0 + delta + b - c * c / (1.0 + a)) * v + s * c / (1.0 + a) - thetap * thetap * s


def pfl_accelerations(params: RobotParams, theta, v):
    """(q'', theta'') of the partially linearised system, eqs. 7-8:
    q'' = v, theta'' = (sin(theta) - v cos(theta)) / (1 + a)."""
    check_reals(theta=theta, v=v)
    return v, (np.sin(theta) - v * np.cos(theta)) / (1.0 + params.a)


def holding_torque(params: RobotParams, theta):
    """Torque (N m) that holds the body still at a constant tilt ``theta`` (rad).

    A still body at tilt theta needs a wheel acceleration xddot = g tan(theta) (eq. 1 with
    thetaddot = 0); eq. 2 then gives T = (r(M+m) + I/r) g tan(theta).
    """
    check_reals(theta=theta)
    M, m, I, r, g = params.M, params.m, params.I, params.r, params.g
    return (r * (M + m) + I / r) * g * np.tan(theta)


def rest_pieces(params: RobotParams, theta: float) -> tuple[float, float]:
    """(J, K) of xddot = (M g l s + alpha J) / K at thetadot = 0, thetaddot = -alpha (eq. 1)."""
    M, Ip, l = params.M, params.Ip, params.l
    return M * l * l + Ip, M * l * math.cos(theta)


#: The paper's plant as a :class:`~.base.Plant`.
PLANT = Plant(
    name="paper",
    summary="eqs. 1-2 as printed: the torque does not act on the body",
    accelerations=accelerations,
    code=0,
    body_reaction=0.0,
    linearise=linearise,
    normalised_accelerations=normalised_accelerations,
    pfl_input=pfl_input,
    pfl_accelerations=lambda params, theta, thetap, v: pfl_accelerations(params, theta, v),
    power=power,
    holding_torque=holding_torque,
    rest_pieces=rest_pieces,
)
