"""The metrics of the turning loop accumulated at every integration step, whatever is recorded
(as :mod:`.stepmetrics` does for the planar loop).

An engine feeds :class:`TurningAccumulator` the state of every member at every step, the two
torques applied from that step on and the references in force. Definitions (per member, over
the step grid up to its end; integrals by the trapezoidal rule):

- ``peak_pitch_rad``: the largest |theta|; ``peak_speed_m_s``, ``peak_yaw_rate_rad_s``;
- ``peak_torque_left_Nm``, ``peak_torque_right_Nm``: each motor's largest |tau|;
  ``torque_energy_N2m2s``: the integral of tau_L^2 + tau_R^2;
- ``ise_speed_error_m2s`` and ``ise_yaw_rate_error_rad2s``: the integrals of (v - v_ref)^2 and
  (psidot - psidot_ref)^2;
- from each wheel's floor forces (:func:`twr.hardware.contact_turning.wheel_forces` under the
  applied torques): ``peak_friction_demand`` (the larger wheel's sqrt(F^2 + S_i^2) / N, inf once
  a wheel is off the floor), ``peak_side_friction_demand`` (|S| / (N_L + N_R)),
  ``min_normal_force_left_N``, ``min_normal_force_right_N``, ``min_normal_force_N`` (the smaller),
  ``liftoff_time_s`` (the first step at which a wheel's normal force is <= 0) and, with a
  friction coefficient mu, ``slip_time_s`` (the first step at which a wheel's friction demand
  exceeds mu); NaN when it never happens;
- with a path: ``cross_track_rms_m`` (sqrt of the integral of d^2 over the span) and
  ``max_cross_track_m``, d the distance of the axle midpoint from the path's polyline;
- with a ``lyapunov`` function (the law's V at the references): ``lyapunov_max_ratio`` (its
  largest value over its start value) and ``lyapunov_max_rise`` (its largest rise from one step
  to the next);
- ``span_s``: the time of the last step counted.
"""

from __future__ import annotations

import math

import numpy as np

from twr.hardware.contact_turning import friction_demands, wheel_forces
from twr.params import RobotParams
from twr.plants.turning import POSE_X, POSE_Y, PSIDOT, THETA, THETADOT, V
from twr.sim.paths import Path
from twr.sim.stepmetrics import LyapunovTrack, TrapezoidIntegral

__all__ = ["FIELDS", "TurningAccumulator"]

#: Keys of the accumulated metrics, each an array over the members.
FIELDS = (
    "peak_pitch_rad",
    "peak_speed_m_s",
    "peak_yaw_rate_rad_s",
    "peak_torque_left_Nm",
    "peak_torque_right_Nm",
    "torque_energy_N2m2s",
    "ise_speed_error_m2s",
    "ise_yaw_rate_error_rad2s",
    "peak_friction_demand",
    "peak_side_friction_demand",
    "min_normal_force_left_N",
    "min_normal_force_right_N",
    "min_normal_force_N",
    "liftoff_time_s",
    "slip_time_s",
    "cross_track_rms_m",
    "max_cross_track_m",
    "lyapunov_max_ratio",
    "lyapunov_max_rise",
    "span_s",
)


class TurningAccumulator:
    """The metrics of N members, updated one step at a time (see the module)."""

    def __init__(
        self,
        n: int,
        params: RobotParams,
        *,
        path: Path | None = None,
        mu: float | None = None,
        lyapunov=None,
    ):
        self.n, self.params, self.path, self.mu, self.lyapunov = n, params, path, mu, lyapunov
        self.peaks = {k: np.zeros(n) for k in ("pitch", "speed", "yaw", "left", "right")}
        self.low = {k: np.full(n, np.nan) for k in ("left", "right")}
        self.demand = np.full(n, np.nan)
        self.side = np.full(n, np.nan)
        self.liftoff = np.full(n, np.nan)
        self.slip = np.full(n, np.nan)
        self.energy, self.ise_speed, self.ise_yaw = (TrapezoidIntegral(n) for _ in range(3))
        self.cross_sq = TrapezoidIntegral(n)
        self.cross_max = np.zeros(n)
        self.v = LyapunovTrack(n)
        self.span = np.zeros(n)
        self.first = np.full(n, np.nan)
        self.seen = np.zeros(n, dtype=bool)
        self.torqued = np.zeros(n, dtype=bool)

    def _peak(self, key, mask, value) -> None:
        self.peaks[key] = np.where(mask, np.maximum(self.peaks[key], value), self.peaks[key])

    def add(self, t, mask, x, torques=None, references=None, rates=None):
        """Count the states ``x`` (N, 8) at time ``t`` (s) of the members in ``mask`` (N,) and,
        when given, the torques (N, 2) applied from ``t`` on, the references (N, 2) in force and
        the state's rates under those torques (N, 8; computed here when not given). Returns
        (lifted, slipped): the members counted at this step whose wheel left the floor or
        slipped (N,) bool."""
        with np.errstate(invalid="ignore", over="ignore", divide="ignore"):
            mask = np.asarray(mask, dtype=bool)
            return self._add(float(t), mask, np.asarray(x, dtype=float), torques, references, rates)

    def _add(self, t, mask, x, torques, references, rates):
        none = np.zeros(self.n, dtype=bool)
        mask = mask & np.all(np.isfinite(x), axis=1)
        if not np.any(mask):
            return none, none
        self.first = np.where(mask & np.isnan(self.first), t, self.first)
        self.span = np.where(mask, t, self.span)
        self.seen |= mask
        self._peak("pitch", mask, np.abs(x[:, THETA]))
        self._peak("speed", mask, np.abs(x[:, V]))
        self._peak("yaw", mask, np.abs(x[:, PSIDOT]))
        if self.path is not None:
            d = self.path.distance(x[:, [POSE_X, POSE_Y]])
            self.cross_sq.add(t, mask, d * d)
            self.cross_max = np.where(mask, np.maximum(self.cross_max, d), self.cross_max)
        if references is not None:
            references = np.asarray(references, dtype=float)
            self.ise_speed.add(t, mask, (x[:, V] - references[:, 0]) ** 2)
            self.ise_yaw.add(t, mask, (x[:, PSIDOT] - references[:, 1]) ** 2)
            if self.lyapunov is not None:
                self._add_lyapunov(mask, x, references)
        if torques is None:
            return none, none
        torques = np.asarray(torques, dtype=float)
        tmask = mask & np.all(np.isfinite(torques), axis=1)
        self.torqued |= tmask
        self.energy.add(t, tmask, torques[:, 0] ** 2 + torques[:, 1] ** 2)
        self._peak("left", tmask, np.abs(torques[:, 0]))
        self._peak("right", tmask, np.abs(torques[:, 1]))
        return self._add_contact(t, tmask, x, torques, rates)

    def _add_lyapunov(self, mask, x, references) -> None:
        v = np.asarray(self.lyapunov(x, references[:, 0], references[:, 1]), dtype=float)
        self.v.add(mask, v)

    def _add_contact(self, t, mask, x, torques, rates):
        known = None if rates is None else (rates[:, V], rates[:, THETADOT], rates[:, PSIDOT])
        forces = wheel_forces(self.params, x, torques[:, 0], torques[:, 1], known)
        demands = friction_demands(forces)
        worst = np.maximum(demands["total_left"], demands["total_right"])
        self.demand = np.where(mask, np.fmax(self.demand, worst), self.demand)
        self.side = np.where(mask, np.fmax(self.side, demands["side"]), self.side)
        for key, normal in (("left", forces.normal_left), ("right", forces.normal_right)):
            self.low[key] = np.where(mask, np.fmin(self.low[key], normal), self.low[key])
        lifted = mask & (np.minimum(forces.normal_left, forces.normal_right) <= 0.0)
        self.liftoff = np.where(lifted & np.isnan(self.liftoff), t, self.liftoff)
        slipped = np.zeros(self.n, dtype=bool)
        if self.mu is not None:
            slipped = mask & ~lifted & (worst > self.mu)
            self.slip = np.where(slipped & np.isnan(self.slip), t, self.slip)
        return lifted, slipped

    def result(self) -> dict[str, np.ndarray]:
        """The metrics (:data:`FIELDS`) of every member; NaN for a member never counted."""
        duration = self.span - np.where(np.isnan(self.first), 0.0, self.first)
        with np.errstate(divide="ignore", invalid="ignore"):
            rms = np.where(duration > 0.0, np.sqrt(self.cross_sq.value / duration), self.cross_max)
        ratio, rise = self.v.result()
        none = np.full(self.n, math.nan)
        cross = (rms, self.cross_max) if self.path is not None else (none, none)
        torqued = self.torqued
        out = {
            "peak_pitch_rad": self.peaks["pitch"],
            "peak_speed_m_s": self.peaks["speed"],
            "peak_yaw_rate_rad_s": self.peaks["yaw"],
            "peak_torque_left_Nm": np.where(torqued, self.peaks["left"], np.nan),
            "peak_torque_right_Nm": np.where(torqued, self.peaks["right"], np.nan),
            "torque_energy_N2m2s": np.where(torqued, self.energy.value, np.nan),
            "ise_speed_error_m2s": self.ise_speed.value,
            "ise_yaw_rate_error_rad2s": self.ise_yaw.value,
            "peak_friction_demand": self.demand,
            "peak_side_friction_demand": self.side,
            "min_normal_force_left_N": self.low["left"],
            "min_normal_force_right_N": self.low["right"],
            "min_normal_force_N": np.fmin(self.low["left"], self.low["right"]),
            "liftoff_time_s": self.liftoff,
            "slip_time_s": self.slip,
            "cross_track_rms_m": cross[0],
            "max_cross_track_m": cross[1],
            "lyapunov_max_ratio": ratio,
            "lyapunov_max_rise": rise,
            "span_s": self.span,
        }
        return {k: np.where(self.seen, v, np.nan).astype(float) for k, v in out.items()}
