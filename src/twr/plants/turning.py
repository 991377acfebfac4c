"""The turning plant: the robot in 3-D on a flat floor, each motor between the body and its
wheel (docs/turning.md).

Generalised coordinates: the axle midpoint (X, Y) on the floor, the heading psi, the pitch
theta and the two wheel angles; the wheels roll without slip and without side slip, so the
wheel angles follow from the path length s and psi (r phi_L = s - d psi, r phi_R = s + d psi,
up to constants) and the pose from Xdot = v cos psi, Ydot = v sin psi. The state:

=====  ========  ======================================================  ======  ===================
index  symbol    meaning                                                 unit    sign
=====  ========  ======================================================  ======  ===================
0      s         path length of the axle midpoint                        m       + forward
1      v         forward speed of the axle midpoint                      m/s     + forward
2      theta     body pitch from upright                                 rad     + leaning forward
3      thetadot  pitch rate                                              rad/s   + leaning forward
4      psi       heading from the floor's X axis                         rad     + to the left (CCW)
5      psidot    yaw rate                                                rad/s   + to the left (CCW)
6      X         axle midpoint on the floor (pose, carried along)        m
7      Y         axle midpoint on the floor (pose, carried along)        m
=====  ========  ======================================================  ======  ===================

Inputs: the torques tau_L, tau_R (N m) of the left and right motor, each on its wheel and -tau
on the body (stator on the body); the left wheel sits at +d along the axle (the left of the
heading). With T = tau_L + tau_R, Delta = tau_R - tau_L, c = cos theta, s = sin theta, the
equations of motion (Lagrange's with the three rolling constraints, derived and checked in
tests/test_turning_derivation.py) read::

    (M + m + I/r^2) vdot + M l c thetaddot - M l s (thetadot^2 + psidot^2) = T / r         (T1)
    M l c vdot + (M l^2 + Ip) thetaddot - (M l^2 + Ixx - Izz) s c psidot^2 - M g l s = -T   (T2)
    J(theta) psiddot + 2 (M l^2 + Ixx - Izz) s c thetadot psidot + M l s v psidot
        = d Delta / r                                                                       (T3)
    J(theta) = Iwd + (m + I/r^2) d^2 + Izz c^2 + (M l^2 + Ixx) s^2

At psidot = 0, T1 and T2 are eqs. 2 and 1r of the reaction plant (:mod:`.reaction`). The
psidot^2 term of T1 and the M l s v psidot term of T3 come from the constraint of no side
slip (a Lagrangian in s and psi alone misses both); they do no work together.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from twr.params import RobotParams, check_reals, real_array, real_values

__all__ = [
    "S",
    "V",
    "THETA",
    "THETADOT",
    "PSI",
    "PSIDOT",
    "POSE_X",
    "POSE_Y",
    "STATE_SIZE",
    "FULL_STATE_SIZE",
    "TurningPlant",
    "PLANT",
    "accelerations",
    "derivatives",
    "linearise",
    "energy",
    "yaw_inertia",
]

S, V, THETA, THETADOT, PSI, PSIDOT, POSE_X, POSE_Y = range(8)
#: The state (s, v, theta, thetadot, psi, psidot), and with the pose (X, Y) the full state.
STATE_SIZE, FULL_STATE_SIZE = 6, 8
STATE_NAMES = ("s", "v", "theta", "thetadot", "psi", "psidot")
STATE_UNITS = ("m", "m/s", "rad", "rad/s", "rad", "rad/s")
POSE_NAMES = ("X", "Y")
POSE_UNITS = ("m", "m")
INPUT_NAMES = ("tau_L", "tau_R")
INPUT_UNITS = ("N m", "N m")


def turning_states(states, name: str = "state") -> np.ndarray:
    """States of the turning plant, (..., 6) or with the pose (..., 8), as a float array;
    anything else is a ``ValueError`` naming ``name``."""
    states = real_array(states, name, finite=False, symbolic=True)
    if states.ndim == 0 or states.shape[-1] not in (6, 8):
        raise ValueError(f"{name} must have 6 or 8 entries on its last axis; got {states.shape}")
    return states


def _values(params: RobotParams):
    params.require_turning("the turning plant")
    return params


def yaw_inertia(params: RobotParams, theta):
    """J(theta) of eq. T3 (kg m^2): the whole robot's inertia about the vertical through the
    axle midpoint, Iwd + (m + I/r^2) d^2 + Izz c^2 + (M l^2 + Ixx) s^2."""
    check_reals(theta=theta)
    p = _values(params)
    s, c = np.sin(theta), np.cos(theta)
    return p.Iwd + (p.m + p.I / p.r**2) * p.d**2 + p.Izz * c * c + (p.M * p.l**2 + p.Ixx) * s * s


def accelerations(params: RobotParams, state, tau_L, tau_R):
    """(vdot, thetaddot, psiddot) in m/s^2, rad/s^2, rad/s^2 of eqs. T1-T3 at the states
    ``state`` (..., 6) or (..., 8) under the motor torques ``tau_L``, ``tau_R`` (N m).

    Vectorised over the leading axes (numpy broadcasting). T1-T2 are solved by Cramer's rule,
    T3 on its own: its mass matrix is block-diagonal (no ψ̇ cross terms in the kinetic energy).
    """
    state = turning_states(state)
    real_values(tau_L, "tau_L", symbolic=True)
    real_values(tau_R, "tau_R", symbolic=True)
    p = _values(params)
    state = np.asarray(state)
    v, th, thd, psid = state[..., V], state[..., THETA], state[..., THETADOT], state[..., PSIDOT]
    M, m, I, Ip, l, r, g = p.M, p.m, p.I, p.Ip, p.l, p.r, p.g
    total = tau_L + tau_R
    s, c = np.sin(th), np.cos(th)
    e = M + m + I / r**2
    jp = M * l * l + Ip
    k = M * l * l + p.Ixx - p.Izz
    f1 = total / r + M * l * s * (thd * thd + psid * psid)
    f2 = M * g * l * s + k * s * c * psid * psid - total
    a = M * l * c
    det = e * jp - a * a
    vdot = (jp * f1 - a * f2) / det
    thetaddot = (e * f2 - a * f1) / det
    yaw = p.d * (tau_R - tau_L) / r - 2.0 * k * s * c * thd * psid - M * l * s * v * psid
    psiddot = yaw / yaw_inertia(p, th)
    return vdot, thetaddot, psiddot


def derivatives(params: RobotParams, state, tau_L, tau_R) -> np.ndarray:
    """d/dt of the full state (..., 8): (v, vdot, thetadot, thetaddot, psidot, psiddot,
    v cos psi, v sin psi)."""
    state = turning_states(state)
    vdot, thdd, psidd = accelerations(params, state, tau_L, tau_R)
    v, psi = state[..., V], state[..., PSI]
    parts = (v, vdot, state[..., THETADOT], thdd, state[..., PSIDOT], psidd)
    out = np.empty(np.broadcast_shapes(*(np.shape(a) for a in parts)) + (FULL_STATE_SIZE,))
    for column, values in enumerate(parts):
        out[..., column] = values
    out[..., POSE_X], out[..., POSE_Y] = v * np.cos(psi), v * np.sin(psi)
    return out


def linearise(params: RobotParams) -> tuple[np.ndarray, np.ndarray]:
    """Jacobians at the upright at rest (A 6x6 per second, B 6x2 state units per second per
    N m) on (s, v, theta, thetadot, psi, psidot) and (tau_L, tau_R).

    Every coupling term of T1-T3 is quadratic in the rates, so A splits into the planar 4x4
    block on (s, v, theta, thetadot), that of the reaction plant, and the yaw block on (psi,
    psidot); B's planar rows are the reaction plant's B for T in both columns, and its yaw row
    is -+ d / (r J(0)).
    """
    p = _values(params)
    M, m, I, Ip, l, r, g = p.M, p.m, p.I, p.Ip, p.l, p.r, p.g
    e, jp, a = M + m + I / r**2, M * l * l + Ip, M * l
    det = e * jp - a * a
    A = np.zeros((STATE_SIZE, STATE_SIZE))
    A[S, V] = A[THETA, THETADOT] = A[PSI, PSIDOT] = 1.0
    A[V, THETA] = -a * M * g * l / det
    A[THETADOT, THETA] = e * M * g * l / det
    B = np.zeros((STATE_SIZE, 2))
    B[V, :] = (jp / r + a) / det
    B[THETADOT, :] = (-e - a / r) / det
    yaw = p.d / (r * float(yaw_inertia(p, 0.0)))
    B[PSIDOT, :] = (-yaw, yaw)
    return A, B


def energy(params: RobotParams, state) -> np.ndarray:
    """Total mechanical energy (J) of body and wheels at the states (..., 6 or 8), potential
    zero at the axle height; its rate is the motors' power T v / r + Delta d psidot / r -
    T thetadot, so it is conserved when tau_L = tau_R = 0::

        1/2 (M + m + I/r^2) v^2 + M l c v thetadot + 1/2 (M l^2 + Ip) thetadot^2
        + 1/2 J(theta) psidot^2 + M g l c
    """
    state = turning_states(state)
    p = _values(params)
    state = np.asarray(state, dtype=float)
    v, th, thd, psid = state[..., V], state[..., THETA], state[..., THETADOT], state[..., PSIDOT]
    M, m, I, Ip, l, r, g = p.M, p.m, p.I, p.Ip, p.l, p.r, p.g
    c = np.cos(th)
    kinetic = (
        0.5 * (M + m + I / r**2) * v * v
        + M * l * c * v * thd
        + 0.5 * (M * l * l + Ip) * thd * thd
        + 0.5 * yaw_inertia(p, th) * psid * psid
    )
    return kinetic + M * g * l * c


@dataclass(frozen=True, eq=False)
class TurningPlant:
    """A model of the robot's motion in 3-D: a sibling of the planar :class:`~.base.Plant`
    (whose accelerations take the pitch and one total torque), with its own state layout and
    two inputs. The planar engines and :data:`twr.plants.PLANTS` do not run it.

    Attributes
    ----------
    name, summary : str
        Its name and one line saying what it is.
    state_names, state_units, pose_names, pose_units, input_names, input_units : tuple
        The layout of its state (s, v, theta, thetadot, psi, psidot), of the pose (X, Y)
        carried after it, and of its inputs (tau_L, tau_R).
    accelerations : (params, state, tau_L, tau_R) -> (vdot, thetaddot, psiddot)
    derivatives : (params, full_state, tau_L, tau_R) -> d full_state / dt
    linearise : (params) -> (A 6x6, B 6x2)
    energy : (params, state) -> J
    """

    name: str
    summary: str
    accelerations: Callable
    derivatives: Callable
    linearise: Callable
    energy: Callable
    state_names: tuple[str, ...] = STATE_NAMES
    state_units: tuple[str, ...] = STATE_UNITS
    pose_names: tuple[str, ...] = POSE_NAMES
    pose_units: tuple[str, ...] = POSE_UNITS
    input_names: tuple[str, ...] = INPUT_NAMES
    input_units: tuple[str, ...] = INPUT_UNITS

    @property
    def state_size(self) -> int:
        """Length of its state vector (without the pose)."""
        return len(self.state_names)

    @property
    def input_size(self) -> int:
        """Number of its inputs."""
        return len(self.input_names)

    def __repr__(self) -> str:
        return f"TurningPlant({self.name!r})"


#: The turning plant.
PLANT = TurningPlant(
    name="turning",
    summary="the robot in 3-D: heading and pose, two motors between body and wheels, rolling "
    "without slip or side slip (docs/turning.md)",
    accelerations=accelerations,
    derivatives=derivatives,
    linearise=linearise,
    energy=energy,
)
