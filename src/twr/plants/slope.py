"""The planar plants on an inclined floor: gravity's component along the slope in both
plants' equations (docs/arena.md, "Pushes and slopes").

The floor rises by the angle ``slope`` (rad, + uphill in the forward direction). The wheel
travel x is measured along the floor; the pitch theta stays the body's angle from the
*vertical* (what an IMU reads, and the upright every law aims at), so the body's angle to
the floor's normal is theta + slope. Lagrange's equations of eqs. 1-2 (and 1r) on the slope,
with c = cos(theta + slope), s = sin(theta), and eps the plant's body reaction (0 paper, 1
reaction)::

    M l c xddot + (M l^2 + Ip) thetaddot - M g l s = -eps T
    (r(M+m) + I/r) xddot + M l r c thetaddot - M l r sin(theta + slope) thetadot^2
        + r (M+m) g sin(slope) = T

At slope 0 they are the plant's own equations. Standing still on the slope takes the
torque r (M+m) g sin(slope) (the weight's component along the floor at the wheel's radius,
:func:`still_torque`), at the tilt where the body's weight balances the motor's reaction
(0 on the paper's plant, :func:`still_tilt`).
"""

from __future__ import annotations

import math

import numpy as np

from twr.params import RobotParams, finite_real
from twr.plants.base import Plant

__all__ = [
    "MAX_SLOPE_DEG",
    "check_slope",
    "slope_accelerations",
    "on_slope",
    "still_torque",
    "still_tilt",
]

#: Steepest floor a run takes, degrees: beyond 45 deg a wheel's grip, not the law, decides.
MAX_SLOPE_DEG = 45.0


def check_slope(slope) -> float:
    """``slope`` (rad) as a float in [-MAX_SLOPE_DEG, MAX_SLOPE_DEG] degrees, otherwise a
    one-line ``ValueError`` naming the range."""
    value = finite_real(slope, "slope", "rad")
    if abs(value) > math.radians(MAX_SLOPE_DEG):
        raise ValueError(
            f"slope must be in [-{MAX_SLOPE_DEG:g}, {MAX_SLOPE_DEG:g}] deg; "
            f"got {math.degrees(value):.6g} deg"
        )
    return value


def slope_accelerations(params: RobotParams, theta, thetadot, torque, slope: float, eps: float):
    """(xddot m/s^2 along the floor, thetaddot rad/s^2) of the equations of the module on a
    floor inclined by ``slope`` (rad), ``eps`` the share of the motor torque the body feels."""
    M, m, I, Ip, l, r, g = params.M, params.m, params.I, params.Ip, params.l, params.r, params.g
    torque = np.asarray(torque, dtype=float)
    c = np.cos(theta + slope)
    a11, a12 = M * l * c, M * l * l + Ip
    a21, a22 = r * (M + m) + I / r, M * l * r * c
    b1 = M * g * l * np.sin(theta) - eps * torque
    b2 = (
        torque
        + M * l * r * np.sin(theta + slope) * thetadot * thetadot
        - r * (M + m) * g * math.sin(slope)
    )
    det = a11 * a22 - a12 * a21
    return (b1 * a22 - a12 * b2) / det, (a11 * b2 - a21 * b1) / det


def still_torque(params: RobotParams, slope: float) -> float:
    """Torque (N m) that holds the robot still on the slope: r (M + m) g sin(slope)."""
    return params.r * (params.M + params.m) * params.g * math.sin(slope)


def still_tilt(params: RobotParams, slope: float, eps: float) -> float:
    """Pitch (rad from the vertical) at which the robot stands still on the slope: the body's
    weight balances the motor's reaction, M g l sin(theta) = eps :func:`still_torque`."""
    return math.asin(eps * still_torque(params, slope) / (params.M * params.g * params.l))


def _holding_torque(params: RobotParams, theta, slope: float, eps: float):
    """Torque (N m) holding the body still (thetadot = thetaddot = 0) at the tilt ``theta``
    (rad) on the slope, the wheels accelerating as they must: from the two equations with
    thetaddot = 0, T = (M g l s K + M l c R) / (M l c + eps K), K = r(M+m) + I/r,
    R = :func:`still_torque`."""
    M, m, I, l, r, g = params.M, params.m, params.I, params.l, params.r, params.g
    k = r * (M + m) + I / r
    c = np.cos(np.asarray(theta, dtype=float) + slope)
    hold = still_torque(params, slope)
    return (M * g * l * np.sin(theta) * k + M * l * c * hold) / (M * l * c + eps * k)


def on_slope(plant: Plant, slope: float) -> Plant:
    """``plant`` on a floor inclined by ``slope`` (rad): a :class:`Plant` of its own with the
    accelerations, power and holding torque of the slope and ``slope`` set, no libtwr code
    (the C engine refuses it by name) and none of the upright's closed forms (linearisation,
    normalised form, PFL, friction bound), which hold on a flat floor only. ``plant`` must be
    of the form of eqs. 1-2 (:attr:`Plant.body_reaction`); a slope of 0 returns it."""
    slope = check_slope(slope)
    plant.require("body_reaction", "a slope")
    if plant.slope != 0.0:
        raise ValueError(f"the plant {plant.name!r} is on a slope already")
    if slope == 0.0:
        return plant
    eps = float(plant.body_reaction)

    def accelerations(params, theta, thetadot, torque):
        return slope_accelerations(params, theta, thetadot, torque, slope, eps)

    def power(params, xdot, thetadot, torque):
        return torque * (xdot / params.r - eps * thetadot)

    def holding_torque(params, theta):
        return _holding_torque(params, theta, slope, eps)

    return Plant(
        name=f"{plant.name} on a {math.degrees(slope):.6g} deg slope",
        summary=f"{plant.summary}; the floor inclined by {math.degrees(slope):.6g} deg",
        accelerations=accelerations,
        body_reaction=eps,
        power=power,
        holding_torque=holding_torque,
        slope=slope,
    )
