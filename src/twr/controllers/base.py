"""The controller interface shared by every law: physical state and speed reference in,
total wheel torque and a status out, vectorised over a batch of states."""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum
from typing import Protocol, runtime_checkable

import numpy as np

__all__ = ["ControlStatus", "ControlOutput", "Controller"]


class ControlStatus(IntEnum):
    """Status of one evaluation of a control law (same codes as the C library)."""

    OK = 0
    #: The LFB law is within its guard of the singularity |theta| = theta_tilde; the torque
    #: returned is 0 and must not be applied as a control.
    SINGULAR = 1
    #: The state had a NaN or an infinite entry, or the torque overflowed; the torque
    #: returned is 0.
    NONFINITE = 2


@dataclass(frozen=True)
class ControlOutput:
    """Torque (N m, shape of the batch) and a :class:`ControlStatus` code per state."""

    torque: np.ndarray
    status: np.ndarray


@runtime_checkable
class Controller(Protocol):
    """What :func:`twr.sim.simulate.simulate` needs of a controller."""

    name: str

    def __call__(self, state: np.ndarray, speed_ref: float = 0.0) -> ControlOutput:
        """Torque for physical states of shape (..., 4) at a speed reference in m/s."""
        ...

    def lyapunov(self, state: np.ndarray, speed_ref: float = 0.0) -> np.ndarray:
        """The controller's Lyapunov (or cost-to-go) function at the states, dimensionless."""
        ...


def nonfinite_guard(state: np.ndarray, torque: np.ndarray, status: np.ndarray):
    """Replace the torque of states with non-finite entries, and a torque that is itself
    not finite (an overflow of the law), by 0 and flag them NONFINITE (as libtwr does)."""
    bad = ~np.all(np.isfinite(state), axis=-1) | ~np.isfinite(torque)
    if np.any(bad):
        torque = np.where(bad, 0.0, torque)
        status = np.where(bad, ControlStatus.NONFINITE, status)
    return torque, status
