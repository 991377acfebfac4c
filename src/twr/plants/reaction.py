"""The reaction plant: the motor's stator is fixed to the body, so the torque T that turns the
wheels acts on the body as -T (docs/reaction-plant.md, section 1).

Same units and signs as :mod:`twr.plants.model`. With T the total torque of the motors
on the wheels, relative to the body, Lagrange's equations in (x, theta) read::

    M l c xddot + (M l^2 + Ip) thetaddot - M g l s = -T                      (1r)
    r (M + m) xddot + M l r c thetaddot - M l r s thetadot^2 + (I/r) xddot = T (2, unchanged)

(c = cos theta, s = sin theta). Eq. 1r is eq. 1 of the paper with the reaction -T on its right.
In normalised variables (q = x/l, tau = t sqrt(g/l), u = T/(M g r)) the reaction adds one group,
rho = r/l::

    c q'' + (1 + a) theta'' - s = -rho u                                     (3r)
    (1 + delta + b) q'' + c theta'' - s theta'^2 = u                          (4)

All functions are vectorised like those of :mod:`twr.plants.model`, which gives the state-level
functions of this plant through :data:`PLANT` (``dynamics``, ``normalised_dynamics``,
``linearise``, ``power``, ``holding_torque`` with ``plant="reaction"``).
"""

from __future__ import annotations

import math

import numpy as np

from twr.params import RobotParams, check_reals, finite_real
from twr.plants import paper
from twr.plants.base import Plant

__all__ = [
    "PLANT",
    "rho",
    "accelerations",
    "pfl_input",
    "pfl_accelerations",
    "holding_torque",
    "rest_pieces",
]


def rho(params: RobotParams) -> float:
    """The reaction plant's extra normalised group r / l (dimensionless)."""
    return params.r / params.l


def accelerations(
    params: RobotParams, theta: np.ndarray, thetadot: np.ndarray, torque: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Wheel and pitch accelerations (m/s^2, rad/s^2) of eqs. 1r and 2, by Cramer's rule.

    ``theta`` in rad, ``thetadot`` in rad/s, ``torque`` (total motor torque T) in N m. The mass
    matrix is that of eqs. 1-2; only the right-hand side of eq. 1 changes (M g l s - T).
    """
    check_reals(theta=theta, thetadot=thetadot, torque=torque)
    return paper.solve(params, theta, thetadot, torque, -np.asarray(torque, dtype=float))


def pfl_input(params: RobotParams, theta, thetap, v):
    """Normalised input u that makes q'' = v on the reaction plant (docs/reaction-plant.md, 3)::

        u = ([(1+a)(1+delta+b) - c^2] v + s c - (1+a) s theta'^2) / (1 + a + rho c)

    The denominator is positive for |theta| < 90 deg (and for every theta when rho < 1+a).
    """
    check_reals(theta=theta, thetap=thetap, v=v)
    a, e, rh = params.a, 1.0 + params.delta + params.b, rho(params)
    s, c = np.sin(theta), np.cos(theta)
    return (((1.0 + a) * e - c * c) * v + s * c - (1.0 + a) * s * thetap * thetap) / (
        1.0 + a + rh * c
    )


def pfl_accelerations(params: RobotParams, theta, thetap, v):
    """(q'', theta'') of the partially linearised reaction plant::

        q'' = v,  theta'' = (s (1 + rho theta'^2) - (c + rho (1+delta+b)) v) / (1 + a + rho c)

    Unlike eq. 8 the pitch acceleration depends on theta' and on v through rho."""
    check_reals(theta=theta, thetap=thetap, v=v)
    a, e, rh = params.a, 1.0 + params.delta + params.b, rho(params)
    s, c = np.sin(theta), np.cos(theta)
    return v, (s * (1.0 + rh * thetap * thetap) - (c + rh * e) * v) / (1.0 + a + rh * c)


def holding_torque(params: RobotParams, theta):
    """Torque (N m) that holds the body still at a constant tilt ``theta`` (rad).

    thetaddot = 0 and thetadot = 0 in eqs. 1r-2: (M l c + r(M+m) + I/r) xddot = M g l s and
    T = (r(M+m) + I/r) xddot.
    """
    check_reals(theta=theta)
    M, m, I, l, r, g = params.M, params.m, params.I, params.l, params.r, params.g
    s, c = np.sin(theta), np.cos(theta)
    k = r * (M + m) + I / r
    return k * M * g * l * s / (M * l * c + k)


def rest_pieces(params: RobotParams, theta: float) -> tuple[float, float]:
    """(J, K) of xddot = (M g l s + alpha J) / K at thetadot = 0, thetaddot = -alpha (eqs.
    1r and 2)."""
    theta = finite_real(theta, "theta", "rad")
    M, m, I, Ip, l, r = params.M, params.m, params.I, params.Ip, params.l, params.r
    c = math.cos(theta)
    return M * l * l + Ip + M * l * r * c, r * (M + m) + I / r + M * l * c


#: The reaction plant as a :class:`~.base.Plant`.
PLANT = Plant(
    name="reaction",
    summary="the motor between body and wheels: the body feels -T (docs/reaction-plant.md)",
    accelerations=accelerations,
    code=1,
    body_reaction=1.0,
    linearise=lambda params: paper.linearisation(params, 1.0),
    normalised_accelerations=lambda params, theta, thetap, u: paper.normalised(
        params, theta, thetap, u, rho(params)
    ),
    pfl_input=pfl_input,
    pfl_accelerations=pfl_accelerations,
    power=lambda params, xdot, thetadot, torque: paper.planar_power(
        params, xdot, thetadot, torque, 1.0
    ),
    holding_torque=holding_torque,
    rest_pieces=rest_pieces,
)
