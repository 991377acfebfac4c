"""The interface of a controller of the turning plant (:mod:`twr.plants.turning`): the state
(s, v, theta, thetadot, psi, psidot, and the pose X, Y), a speed reference (m/s) and a yaw-rate
reference (rad/s) in, the two motor torques tau_L, tau_R (N m) and a status out, vectorised
over a batch of states (the references broadcast against the batch).

Every law of the turning plant acts on T = tau_L + tau_R (pitch and speed, the planar plants'
total torque) and Delta = tau_R - tau_L (the yaw): :func:`wheel_torques` turns the pair into the
two motors' torques.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from twr.controllers.base import ControlStatus

__all__ = [
    "TurningControlOutput",
    "TurningController",
    "wheel_torques",
    "turning_output",
]


@dataclass(frozen=True)
class TurningControlOutput:
    """The motors' torques tau_L, tau_R (N m, shape of the batch) and a
    :class:`~twr.controllers.base.ControlStatus` code per state."""

    tau_left: np.ndarray
    tau_right: np.ndarray
    status: np.ndarray


@runtime_checkable
class TurningController(Protocol):
    """What the turning loop (:mod:`twr.sim.turning_loop`) needs of a controller."""

    name: str

    def __call__(self, state, speed_ref=0.0, yaw_rate_ref=0.0) -> TurningControlOutput:
        """Torques for states (..., 6 or 8) at the references (m/s, rad/s)."""
        ...

    def lyapunov(self, state, speed_ref=0.0, yaw_rate_ref=0.0) -> np.ndarray:
        """The law's Lyapunov (or cost-to-go) function at the states, dimensionless."""
        ...

    def describe(self) -> dict:
        """Its gains and settings, for reports and JSON."""
        ...


#: The codes as plain integers (an enum member's lookup costs more than the arithmetic here).
_OK, _NONFINITE = int(ControlStatus.OK), int(ControlStatus.NONFINITE)


def wheel_torques(total, difference):
    """(tau_L, tau_R) = ((T - Delta)/2, (T + Delta)/2), N m, of the total torque T and the
    difference Delta = tau_R - tau_L."""
    return 0.5 * (total - difference), 0.5 * (total + difference)


def turning_output(state, tau_left, tau_right, status) -> TurningControlOutput:
    """The output of a law with every torque of a non-finite state, and every torque that is not
    finite itself, replaced by 0 and flagged NONFINITE (both wheels, as libtwr's guard does)."""
    state = np.asarray(state, dtype=float)
    good = np.isfinite(np.sum(state, axis=-1) + tau_left + tau_right)
    status = np.where(good, status, _NONFINITE).astype(np.int8)
    keep = good & (status == _OK)
    return TurningControlOutput(
        tau_left=np.where(keep, tau_left, 0.0),
        tau_right=np.where(keep, tau_right, 0.0),
        status=status,
    )
