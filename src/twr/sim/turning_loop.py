"""The turning robot's closed loop as data: :class:`TurningLoop` (what to simulate on the
turning plant, :mod:`twr.plants.turning`), its statuses and what an engine returns.

The state of a member is the turning plant's full state (s, v, theta, thetadot, psi, psidot,
X, Y); the law (:mod:`twr.controllers.turning`) gives the two motors' torques, each clipped to
the per-wheel ``torque_limit``; the references (:mod:`.references`, :mod:`.pursuit`) give the
speed and yaw rate it tracks. Besides the planar loop's ends (:class:`~twr.sim.loop.SimStatus`,
the same codes) a member ends when a wheel lifts off or, with a friction coefficient ``mu``,
slips: the rigid rolling model is void from there on (docs/turning.md, section 4). A member
whose tracker is done (it reached the end of its path) ends ARRIVED.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import IntEnum
from typing import NamedTuple

import numpy as np

from twr.controllers.turning import TurningController
from twr.params import RobotParams, finite_real
from twr.sim.loop import (
    ATOL_RANGE,
    RTOL_RANGE,
    STATUS_MESSAGES,
    SimStatus,
    StepGrid,
    checked_grid,
    checked_multiple,
    checked_record_every,
    number_in_range,
    positive_number,
)
from twr.sim.paths import Path
from twr.sim.pursuit import PurePursuit
from twr.sim.references import ConstantReference, ProfileReference

__all__ = [
    "TurningStatus",
    "TURNING_MESSAGES",
    "TurningLoop",
    "TurningResult",
    "saturate_wheels",
]


#: How a member of the turning loop ended: the codes of :class:`~twr.sim.loop.SimStatus` (0-4)
#: and LIFTED_OFF (5), SLIPPED (6), ARRIVED (7).
TurningStatus = IntEnum(
    "TurningStatus",
    {**{s.name: s.value for s in SimStatus}, "LIFTED_OFF": 5, "SLIPPED": 6, "ARRIVED": 7},
    module=__name__,
)
TurningStatus.__doc__ = "How a member of the turning loop ended (0-4 are SimStatus's codes)."


TURNING_MESSAGES = {
    **{TurningStatus(code): text for code, text in STATUS_MESSAGES.items()},
    TurningStatus.LIFTED_OFF: "lifted off: a wheel's normal force reached zero (the model ends)",
    TurningStatus.SLIPPED: "slipped: a wheel needed more friction than mu (the model ends)",
    TurningStatus.ARRIVED: "arrived: reached the end of the path",
}

#: The references a loop takes.
REFERENCES = (ConstantReference, ProfileReference, PurePursuit)


@dataclass(frozen=True)
class TurningLoop(StepGrid):
    """One closed loop of the turning plant, validated on construction (SI units).

    Parameters
    ----------
    params : RobotParams
        The robot simulated, with its turning parameters.
    controller : TurningController
        A law of :mod:`twr.controllers.lfb_turning` or :mod:`twr.controllers.lqr_turning`.
    t_final, dt : float
        Horizon and RK4 step (and output interval, times ``record_every``), s.
    reference : ConstantReference, ProfileReference or PurePursuit
        What the law tracks; checked against the inner wheel's lift-off on construction (a
        tracker bounds its own turns).
    torque_limit : float or None
        Each motor's torque limit, N m (symmetric); None for unlimited.
    record_every : int
        Keep every ``record_every``-th step in the output.
    fall_angle : float
        |theta| at which the robot has fallen, rad.
    mu : float or None
        Friction coefficient of the floor: a wheel whose friction demand exceeds it slips and
        the member ends SLIPPED; None records the demand only.
    path : Path or None
        The path whose distance (the cross-track error) the metrics accumulate; a tracker's
        own path by default.
    end_at_contact_loss : bool
        Whether a wheel off the floor (or slipping, with ``mu``) ends the member (the default:
        the rolling model is void there); False runs eqs. T1-T3 on regardless and only records
        when it happened (``liftoff_time_s``, ``slip_time_s``), to study the equations.
    rtol, atol : float
        Tolerances of the DOP853 reference engine.
    """

    params: RobotParams
    controller: TurningController
    t_final: float
    dt: float = 1e-3
    reference: ConstantReference | ProfileReference | PurePursuit = ConstantReference()
    torque_limit: float | None = None
    record_every: int = 1
    fall_angle: float = math.pi / 2
    mu: float | None = None
    path: Path | None = None
    end_at_contact_loss: bool = True
    rtol: float = 1e-10
    atol: float = 1e-12

    def __post_init__(self) -> None:
        def put(name, value):
            object.__setattr__(self, name, value)

        if not isinstance(self.params, RobotParams):
            raise ValueError(f"params must be a RobotParams; got {self.params!r}")
        self.params.require_turning("the turning loop")
        if not isinstance(self.controller, TurningController):
            raise ValueError(
                "controller must be a law of the turning plant (twr.controllers.lfb_turning or "
                f"lqr_turning); got {self.controller!r}"
            )
        t_final, dt = checked_grid(self.t_final, self.dt)
        put("t_final", t_final)
        put("dt", dt)
        if not isinstance(self.reference, REFERENCES):
            raise ValueError(
                "reference must be a ConstantReference, ProfileReference or PurePursuit; got "
                f"{self.reference!r}"
            )
        if self.reference.period is None:
            self.reference.check(self.params)
        else:
            checked_multiple("the tracker's period", self.reference.period, dt)
        if self.torque_limit is not None:
            put("torque_limit", positive_number("torque_limit", self.torque_limit, "N m"))
        checked_record_every(self.record_every)
        put("fall_angle", positive_number("fall_angle", self.fall_angle, "rad"))
        if self.mu is not None:
            put("mu", finite_real(self.mu, "mu", positive=True))
        if self.path is None and isinstance(self.reference, PurePursuit):
            put("path", self.reference.path)
        if self.path is not None and not isinstance(self.path, Path):
            raise ValueError(f"path must be a twr.sim.paths.Path; got {self.path!r}")
        if not isinstance(self.end_at_contact_loss, bool):
            raise ValueError(
                f"end_at_contact_loss must be True or False; got {self.end_at_contact_loss!r}"
            )
        put("rtol", number_in_range("rtol", self.rtol, *RTOL_RANGE))
        put("atol", number_in_range("atol", self.atol, *ATOL_RANGE))

    @property
    def hold_steps(self) -> int | None:
        """Integration steps per sample of a sampled reference (None for a time reference)."""
        period = self.reference.period
        return None if period is None else int(round(period / self.dt))

    def torques(self, states, speed_ref, yaw_rate_ref):
        """(torques (N, 2) N m after the limit, limit active (N, 2), the law's status (N,)) at
        the states (N, 8) and references."""
        out = self.controller(states, speed_ref, yaw_rate_ref)
        tau = np.stack([out.tau_left, out.tau_right], axis=-1)
        tau, sat = saturate_wheels(tau, self.torque_limit)
        return tau, sat, np.asarray(out.status)


class TurningResult(NamedTuple):
    """What a turning engine returns for N members and K samples."""

    #: Sample times (K,), s.
    t: np.ndarray
    #: Full states (N, K, 8); NaN after a member's end.
    states: np.ndarray
    #: Applied torques tau_L, tau_R (N, K, 2), N m.
    torques: np.ndarray
    #: Whether each wheel's limit was active (N, K, 2).
    saturated: np.ndarray
    #: The speed (m/s) and yaw-rate (rad/s) references in force at each sample (N, K, 2).
    references: np.ndarray
    #: :class:`TurningStatus` code of each member (N,).
    status: np.ndarray
    #: Time of each member's end (N,), s.
    end_time: np.ndarray
    #: Metrics accumulated at every step (:data:`twr.sim.turning_metrics.FIELDS`).
    metrics: dict


def saturate_wheels(torques, torque_limit: float | None):
    """Clip each wheel's torque (N m) to +-``torque_limit``; also return where it was active."""
    if torque_limit is None:
        return torques, np.zeros(np.shape(torques), dtype=bool)
    return np.clip(torques, -torque_limit, torque_limit), np.abs(torques) > torque_limit
