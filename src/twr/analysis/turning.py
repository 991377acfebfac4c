"""What a run of the turning robot (:class:`twr.sim.turning.TurningTrajectory`) did, from its
step metrics (accumulated at every integration step, :mod:`twr.sim.turning_metrics`): the
summaries of ``twr simulate --model 3d`` and ``twr drive``."""

from __future__ import annotations

import math

import numpy as np

from twr.plants.turning import PSIDOT, V
from twr.sim.turning import TurningTrajectory
from twr.sim.turning_loop import TurningStatus

__all__ = ["run_summary", "drive_summary"]


def _finite_or_none(value: float):
    return None if value is None or not math.isfinite(value) else float(value)


def run_summary(traj: TurningTrajectory) -> dict:
    """The status and the metrics of a single run in the units of its keys: peaks, each
    motor's peak torque (``peak_torque_Nm``: ``left``, ``right``), the contact (friction
    demand, smallest normal force, lift-off and slip times, null when none) and the final
    speed and yaw-rate errors."""
    m = traj.metrics
    valid = np.flatnonzero(np.isfinite(traj.state[:, V]))
    last = traj.state[valid[-1]] if valid.size else np.full(traj.state.shape[-1], np.nan)
    ref = traj.reference[valid[-1]] if valid.size else np.full(2, np.nan)
    return {
        "status": TurningStatus(traj.status).name.lower(),
        "message": traj.message,
        "time_s": float(traj.end_time),
        "max_pitch_deg": math.degrees(m["peak_pitch_rad"]),
        "peak_torque_Nm": {"left": m["peak_torque_left_Nm"], "right": m["peak_torque_right_Nm"]},
        "torque_energy_N2m2s": m["torque_energy_N2m2s"],
        "peak_friction_demand": m["peak_friction_demand"],
        "peak_side_friction_demand": m["peak_side_friction_demand"],
        "min_normal_force_N": m["min_normal_force_N"],
        "min_normal_force_left_N": m["min_normal_force_left_N"],
        "min_normal_force_right_N": m["min_normal_force_right_N"],
        "lifted_off": math.isfinite(m["liftoff_time_s"]),
        "liftoff_time_s": _finite_or_none(m["liftoff_time_s"]),
        "slip_time_s": _finite_or_none(m["slip_time_s"]),
        "ise_speed_error_m2s": m["ise_speed_error_m2s"],
        "ise_yaw_rate_error_rad2s": m["ise_yaw_rate_error_rad2s"],
        "final_speed_error_m_s": float(last[V] - ref[0]),
        "final_yaw_rate_error_rad_s": float(last[PSIDOT] - ref[1]),
        "lyapunov_max_ratio": m["lyapunov_max_ratio"],
    }


def drive_summary(traj: TurningTrajectory) -> dict:
    """:func:`run_summary` with the path: ``completed`` (the robot reached the end of the path
    without falling, lifting a wheel or slipping), the RMS and the largest cross-track error
    (m, against the path's polyline at every integration step)."""
    return {
        "completed": int(traj.status) == TurningStatus.ARRIVED,
        "cross_track_rms_m": traj.metrics["cross_track_rms_m"],
        "max_cross_track_m": traj.metrics["max_cross_track_m"],
        **run_summary(traj),
    }
