"""Helpers shared by the experiments: scenario -> robot and controllers, trajectory ->
saved arrays and metrics, and the comparison figure."""

from __future__ import annotations

import math

import numpy as np
from scipy.integrate import cumulative_trapezoid

from twr.analysis.metrics import summary
from twr.controllers import LFBController
from twr.design import GAIN_PRESETS, lfb_gains, slowest_rate, slowest_rate_bound
from twr.params import RobotParams, preset
from twr.plants import plant_of_table
from twr.sim.simulate import Trajectory
from twr.sim.stepmetrics import SPEED_BAND_M_S

__all__ = [
    "robot",
    "lfb_gain_sets",
    "lfb_controller",
    "rest_state",
    "traj_arrays",
    "traj_metrics",
    "oscillations",
    "gains_dict",
]

#: The LFB gain sets every experiment compares (the presets of :mod:`twr.design`).
GAIN_SETS = GAIN_PRESETS


def robot(scenario: dict, plants=("paper",)) -> RobotParams:
    """The robot of a scenario: ``[robot] preset`` with optional overrides. Its ``plant``
    (default ``paper``) must be one of ``plants``, the plants the experiment models: the
    paper's reproductions run on the paper's plant only."""
    spec = dict(scenario.get("robot", {}))
    plant = plant_of_table(spec, "scenario [robot]", "paper")
    if plant not in plants:
        raise ValueError(
            f"scenario [robot]: plant must be one of {list(plants)} for this experiment (a "
            f"reproduction of the paper runs on its plant); got {plant!r}"
        )
    spec.pop("plant", None)
    params = preset(spec.pop("preset", "paper"))
    return params.replace(**spec) if spec else params


def lfb_controller(params: RobotParams, theta_tilde_deg: float, which: str) -> LFBController:
    """``designed``: :func:`twr.design.design_lfb` (triple pole at the rate bound);
    ``paper``: the paper's scaling kv = 1, kw = 1/(1+a)^2 with its best kd."""
    ctrl = LFBController(params, lfb_gains(params, which, math.radians(theta_tilde_deg)))
    ctrl.name = f"LFB ({which} gains)"
    return ctrl


def lfb_gain_sets(params: RobotParams, theta_tilde_deg: float) -> dict[str, LFBController]:
    """One LFB controller per gain set of :data:`GAIN_SETS` at the certified tilt (deg)."""
    return {w: lfb_controller(params, theta_tilde_deg, w) for w in GAIN_SETS}


def gains_dict(params: RobotParams, ctrl) -> dict:
    """Gains and linear decay rates of a controller, for the metrics."""
    if isinstance(ctrl, LFBController):
        return {
            **ctrl.describe(),
            "slowest_rate_per_s": slowest_rate(params, ctrl.gains),
            "rate_bound_per_s": slowest_rate_bound(params, ctrl.gains.k1),
        }
    eig = ctrl.closed_loop_eigenvalues()
    d = {**ctrl.describe(), "slowest_rate_per_s": float(-np.max(eig.real))}
    if hasattr(ctrl, "weights"):
        d["weights"] = dict(ctrl.weights)
    return d


def rest_state(pitch_deg: float, speed: float = 0.0) -> np.ndarray:
    """At rest (zero pitch rate) at the given pitch, wheel speed ``speed`` m/s."""
    return np.array([0.0, speed, math.radians(pitch_deg), 0.0])


def traj_arrays(traj: Trajectory, prefix: str) -> dict[str, np.ndarray]:
    """The signals the comparison figures need, under ``prefix_``: t (s), pitch (deg), pitch
    rate (deg/s), speed (m/s), torque (N m) and the running ISE of pitch (rad^2 s)."""
    th = traj.theta
    ok = np.isfinite(th)
    ise = np.full(th.shape, np.nan)
    if ok.sum() > 1:
        ise[ok] = cumulative_trapezoid(th[ok] ** 2, traj.t[ok], initial=0.0)
    return {
        f"{prefix}_t": traj.t,
        f"{prefix}_pitch_deg": np.degrees(th),
        f"{prefix}_rate_deg_s": np.degrees(traj.thetadot),
        f"{prefix}_speed_m_s": traj.xdot,
        f"{prefix}_torque_Nm": traj.torque,
        f"{prefix}_ise_rad2s": ise,
    }


def oscillations(y, threshold: float) -> int:
    """Number of sign changes of ``y`` with hysteresis: a change counts when ``y`` has gone
    from beyond +threshold to beyond -threshold or back."""
    y = np.asarray(y, dtype=float)
    y = y[np.isfinite(y)]
    sign, count = 0, 0
    for v in y:
        s = 1 if v > threshold else (-1 if v < -threshold else 0)
        if s and sign and s != sign:
            count += 1
        if s:
            sign = s
    return count


def _oscillation_counts(traj: Trajectory, torque: np.ndarray, peak_t: float) -> dict:
    """The torque's (hysteresis 2 % of its peak) and the pitch's (0.5 deg) oscillation counts,
    from a record of every integration step: a coarser record misses the sign changes between
    its samples (a torque that chatters from step to step), so it is refused."""
    every = traj.meta.get("record_every", 1)
    if every != 1:
        raise ValueError(
            f"the oscillation counts need a record of every integration step; this run was "
            f"recorded every {every} steps (give record_every = 1)"
        )
    return {
        "torque_oscillations": oscillations(torque, 0.02 * peak_t) if torque.size else 0,
        "pitch_oscillations": oscillations(np.degrees(traj.theta), 0.5),
    }


def traj_metrics(traj: Trajectory, speed_ref: float = 0.0) -> dict:
    """:func:`twr.analysis.metrics.summary` plus the peak speed, the total variation of the torque
    (N m, a smoothness measure), the torque's and pitch's oscillation counts, and the loop settling
    time (the later of pitch and speed)."""
    from twr.design.matching import loop_settling_time

    m = {k: v for k, v in summary(traj).items() if k != "message"}
    torque = traj.torque[np.isfinite(traj.torque)]
    peak_t = float(np.max(np.abs(torque))) if torque.size else math.nan
    sm = traj.step_metrics  # accumulated at every step (the samples only as a fallback)
    m.update(
        {
            "peak_speed_m_s": float(np.nanmax(np.abs(traj.xdot)))
            if sm is None
            else float(sm["peak_speed_m_s"]),
            "peak_speed_error_m_s": float(np.nanmax(np.abs(traj.xdot - speed_ref)))
            if sm is None or speed_ref != traj.meta["speed_ref"]
            else float(sm["peak_speed_error_m_s"]),
            "torque_total_variation_Nm": float(np.sum(np.abs(np.diff(torque))))
            if sm is None or "torque_total_variation_Nm" not in sm
            else float(sm["torque_total_variation_Nm"]),
            **_oscillation_counts(traj, torque, peak_t),
            "loop_settling_time_s": loop_settling_time(traj),
            # the same with the speed's band 0.02 m/s wide instead of 2 % of its transient
            "loop_settling_time_abs_band_s": loop_settling_time(
                traj, speed_band_m_s=SPEED_BAND_M_S
            ),
            "final_pitch_rate_deg_s": float(
                np.degrees(traj.thetadot[np.isfinite(traj.thetadot)][-1])
            )
            if np.isfinite(traj.thetadot).any()
            else math.nan,
        }
    )
    return m
