"""A push: a horizontal impulse on the body, and the jump of the velocities it makes.

An impulse ``J`` (N s, + forward) struck horizontally at the point of the body's axis
``height`` above the axle (m, along the body) changes the generalised momenta of (x, theta)
by the generalised impulse of that point, Q = (J cos(slope), J height cos(theta)); the
velocities jump by ``Mass^-1 Q`` with the mass matrix of the Lagrangian (the same on both
plants: the motor torque is finite and gives no impulse)::

    Mass = [[M + m + I/r^2,            M l cos(theta + slope)],
            [M l cos(theta + slope),   M l^2 + Ip            ]]

The positions do not move during the impulse. The floor's impulses act at the contact
point, so the robot's angular momentum about that point grows by J times the struck point's
height above the floor (checked in tests/test_push_slope.py).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from twr.params import RobotParams, finite_real
from twr.plants.layout import THETA, THETADOT, XDOT

__all__ = ["Push", "MAX_IMPULSE", "MAX_HEIGHT", "mass_matrix", "velocity_jump", "apply_push"]

#: Largest |impulse| of a push, N s (a 100 kg robot thrown at 10 m/s).
MAX_IMPULSE = 1000.0
#: Highest point a push strikes, m above the axle.
MAX_HEIGHT = 10.0


@dataclass(frozen=True)
class Push:
    """One push of a run.

    Parameters
    ----------
    impulse : float
        J, N s, + forward, in [-MAX_IMPULSE, MAX_IMPULSE].
    time : float
        When it strikes, s >= 0 (a multiple of the run's step, checked by the loop).
    height : float or None
        Where on the body's axis it strikes, m above the axle in [0, MAX_HEIGHT]; None
        strikes the centre of mass (the robot's l).
    """

    impulse: float
    time: float = 0.0
    height: float | None = None

    def __post_init__(self) -> None:
        impulse = finite_real(self.impulse, "push impulse", "N s")
        if abs(impulse) > MAX_IMPULSE:
            raise ValueError(
                f"push impulse must be in [-{MAX_IMPULSE:g}, {MAX_IMPULSE:g}] N s; got {impulse:g}"
            )
        time = finite_real(self.time, "push time", "s")
        if time < 0.0:
            raise ValueError(f"push time must be a finite number >= 0 s; got {time:g}")
        object.__setattr__(self, "impulse", impulse)
        object.__setattr__(self, "time", time)
        if self.height is not None:
            height = finite_real(self.height, "push height", "m")
            if not 0.0 <= height <= MAX_HEIGHT:
                raise ValueError(
                    f"push height must be in [0, {MAX_HEIGHT:g}] m above the axle; got {height:g}"
                )
            object.__setattr__(self, "height", height)

    def height_on(self, params: RobotParams) -> float:
        """Where it strikes on this robot, m above the axle."""
        return params.l if self.height is None else self.height


def mass_matrix(params: RobotParams, theta, slope: float = 0.0) -> np.ndarray:
    """The Lagrangian's mass matrix of (x, theta) at the pitch ``theta`` (rad), shape
    (..., 2, 2): kg, kg m, kg m^2."""
    M, m, I, Ip, l, r = params.M, params.m, params.I, params.Ip, params.l, params.r
    c = M * l * np.cos(np.asarray(theta, dtype=float) + slope)
    out = np.empty(np.shape(c) + (2, 2))
    out[..., 0, 0] = M + m + I / r**2
    out[..., 0, 1] = out[..., 1, 0] = c
    out[..., 1, 1] = M * l * l + Ip
    return out


def velocity_jump(params: RobotParams, theta, push: Push, slope: float = 0.0):
    """(delta xdot m/s, delta thetadot rad/s) that ``push`` makes at the pitch ``theta``."""
    theta = np.asarray(theta, dtype=float)
    h = push.height_on(params)
    q = np.stack(
        np.broadcast_arrays(push.impulse * math.cos(slope), push.impulse * h * np.cos(theta)),
        axis=-1,
    )
    d = np.linalg.solve(mass_matrix(params, theta, slope), q[..., None])[..., 0]
    return d[..., 0], d[..., 1]


def apply_push(params: RobotParams, state: np.ndarray, push: Push, slope: float = 0.0):
    """The states (..., 4) just after ``push``: the velocities jumped, positions unchanged."""
    state = np.array(state, dtype=float)
    dv, dw = velocity_jump(params, state[..., THETA], push, slope)
    state[..., XDOT] += dv
    state[..., THETADOT] += dw
    return state
