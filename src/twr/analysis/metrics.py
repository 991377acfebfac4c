"""Performance metrics of one trajectory, each a small documented function of sampled signals.

Signals are 1-D arrays over the sample times ``t`` (s); trailing NaN (after a member ended)
are ignored. Integrals use the trapezoidal rule on the samples.

:func:`summary` and the settling times of a simulated trajectory take the integrals, peaks and
settling times the engine accumulated at every integration step (``traj.step_metrics``, see
:mod:`twr.sim.stepmetrics`), so they do not depend on how often it was recorded; the functions of
samples serve trajectories from elsewhere (a file, a hand-made series).
"""

from __future__ import annotations

import math

import numpy as np

from twr.params import finite_real, real_array
from twr.sim.simulate import SimStatus, Trajectory
from twr.sim.stepmetrics import BAND, SPEED_BAND_M_S

__all__ = [
    "SUMMARY_LABELS",
    "SETTLING_BAND",
    "settling_time",
    "settling_time_pitch",
    "settling_time_speed",
    "overshoot_pct",
    "ise",
    "peak_abs",
    "torque_energy",
    "rms_error",
    "summary",
]

#: Half-width of the settling band as a fraction of the size of the transient.
SETTLING_BAND = BAND


def _stepped(traj: Trajectory, key: str, band: float = SETTLING_BAND):
    """The engine's step-accumulated value of ``key`` for a single trajectory, or None (no
    accumulated metrics, or a band other than the accumulated one)."""
    sm = traj.step_metrics
    if sm is None or band != BAND or traj.batched:
        return None
    return float(sm[key])


def _valid(t, y, name: str = "y"):
    """The samples of a series (t, y) where y is finite; t and y are checked: 1-D real numbers
    of one length."""
    t = real_array(t, "t", finite=False)
    y = _signal(y, name)
    if t.shape != y.shape:
        raise ValueError(f"t and {name} must be 1-D of one length; got {t.shape} and {y.shape}")
    keep = np.isfinite(y)
    return t[keep], y[keep]


def _signal(y, name: str = "y") -> np.ndarray:
    y = real_array(y, name, finite=False)
    if y.ndim != 1:
        raise ValueError(f"{name} must be 1-D samples; got shape {y.shape}")
    return y


def _band(band) -> float:
    return finite_real(band, "band", positive=True, high=1.0)


def settling_time(t, y, target: float, *, band: float = SETTLING_BAND) -> float:
    """First time after which ``y`` stays within ``band`` times the transient size of
    ``target`` until the last sample, s.

    The transient size is |y(0) - target|. When it is zero (the signal starts on its target,
    as the speed does under a zero speed reference from rest) it is the largest excursion
    max |y - target| instead, so the band is 2 % of the peak deviation; a signal that never
    leaves its target settles at t = 0. Returns NaN when the signal has not settled by the
    last sample (or ends before the horizon).
    """
    t, y = _valid(t, y)
    target, band = finite_real(target, "target"), _band(band)
    if y.size == 0:
        return math.nan
    error = np.abs(y - target)
    size = error[0] if error[0] > 0 else float(np.max(error))
    if size == 0:
        return 0.0
    outside = np.nonzero(error > band * size)[0]
    if outside.size == 0:
        return float(t[0])
    last = outside[-1]
    if last == len(t) - 1:
        return math.nan
    return float(t[last + 1])


def settling_time_pitch(traj: Trajectory, band: float = SETTLING_BAND) -> float:
    """2 % settling time of the pitch towards the upright (theta = 0), s."""
    band = _band(band)
    if traj.status != SimStatus.COMPLETED:
        return math.nan
    stepped = _stepped(traj, "settling_time_pitch_s", band)
    return settling_time(traj.t, traj.theta, 0.0, band=band) if stepped is None else stepped


def settling_time_speed(
    traj: Trajectory, band: float = SETTLING_BAND, absolute_m_s: float | None = None
) -> float:
    """2 % settling time of the wheel speed towards the speed reference, s; with
    ``absolute_m_s`` the time to stay within that many m/s of it instead (accumulated at
    every step for :data:`twr.sim.stepmetrics.SPEED_BAND_M_S`)."""
    band = _band(band)
    if absolute_m_s is not None:
        absolute_m_s = finite_real(absolute_m_s, "absolute_m_s", "m/s", positive=True)
    if traj.status != SimStatus.COMPLETED:
        return math.nan
    if absolute_m_s is not None:
        sm = traj.step_metrics
        if absolute_m_s == SPEED_BAND_M_S and sm is not None and not traj.batched:
            return float(sm["settling_time_speed_abs_s"])
        t, y = _valid(traj.t, traj.xdot)
        out = np.nonzero(np.abs(y - traj.meta["speed_ref"]) > absolute_m_s)[0]
        if y.size == 0 or (out.size and out[-1] == y.size - 1):
            return math.nan
        return float(t[out[-1] + 1]) if out.size else float(t[0])
    stepped = _stepped(traj, "settling_time_speed_s", band)
    if stepped is not None:
        return stepped
    return settling_time(traj.t, traj.xdot, traj.meta["speed_ref"], band=band)


def overshoot_pct(y, target: float = 0.0) -> float:
    """Largest excursion past ``target`` on the side opposite to the start, in percent of
    the initial distance |y(0) - target| (0 when the signal never crosses; NaN for a zero
    initial distance)."""
    y = _signal(y)
    target = finite_real(target, "target")
    y = y[np.isfinite(y)]
    if y.size == 0:
        return math.nan
    start = y[0] - target
    if start == 0:
        return math.nan
    past = -np.sign(start) * (y - target)
    return float(max(0.0, np.max(past)) / abs(start) * 100.0)


def ise(t, y, target: float = 0.0) -> float:
    """Integral of the squared error (y - target)^2 dt, in (unit of y)^2 s."""
    t, y = _valid(t, y)
    target = finite_real(target, "target")
    with np.errstate(over="ignore"):  # a far target: the integral is inf, as it should be
        return float(np.trapezoid((y - target) ** 2, t)) if y.size > 1 else 0.0


def peak_abs(y) -> float:
    """Largest |y| over the valid samples."""
    y = _signal(y)
    y = y[np.isfinite(y)]
    return float(np.max(np.abs(y))) if y.size else math.nan


def torque_energy(t, torque) -> float:
    """Integral of T^2 dt, N^2 m^2 s (a proxy of the motors' copper losses)."""
    _valid(t, torque, "torque")
    return ise(t, torque, 0.0)


def rms_error(t, y, target: float) -> float:
    """Root-mean-square of y - target over the valid span, in the unit of y."""
    t, y = _valid(t, y)
    target = finite_real(target, "target")
    if y.size < 2 or t[-1] == t[0]:
        return math.nan
    return math.sqrt(ise(t, y, target) / (t[-1] - t[0]))


#: Labels with units of the :func:`summary` metrics, in display order.
SUMMARY_LABELS = {
    "settling_time_pitch_s": "pitch 2% settling time (s)",
    "settling_time_speed_s": "speed 2% settling time (s)",
    "overshoot_pitch_pct": "pitch overshoot (%)",
    "ise_pitch_rad2s": "ISE of pitch (rad^2 s)",
    "peak_torque_Nm": "peak |torque| (N m)",
    "initial_torque_Nm": "initial torque (N m)",
    "torque_energy_N2m2s": "integral of T^2 (N^2 m^2 s)",
    "speed_rms_error_m_s": "speed RMS error (m/s)",
    "final_pitch_error_deg": "final pitch (deg)",
    "final_speed_error_m_s": "final speed error (m/s)",
    "lyapunov_max_ratio": "max V / V(0)",
    "lyapunov_max_rise": "largest rise of V in a step",
    "peak_friction_demand": "peak friction |F_t|/F_n",
    "min_normal_force_N": "min normal force (N)",
    "lifted_off": "wheels lifted off",
    "liftoff_time_s": "lift-off time (s)",
}

#: Metrics of :func:`summary` that only the engine's step accumulation gives (NaN without it).
STEP_ONLY = (
    "lyapunov_max_ratio",
    "lyapunov_max_rise",
    "peak_friction_demand",
    "min_normal_force_N",
    "liftoff_time_s",
)


def summary(traj: Trajectory) -> dict[str, float | str]:
    """Every metric of one trajectory under the names the CLI and reports use: from the
    engine's step-accumulated metrics when it has them (over the span the run lived), from
    the samples otherwise."""
    ref = traj.meta["speed_ref"]
    theta_end = traj.theta[np.isfinite(traj.theta)]
    speed_end = traj.xdot[np.isfinite(traj.xdot)]
    out = {
        "status": SimStatus(traj.status).name.lower(),
        "message": traj.message,
        "settling_time_pitch_s": settling_time_pitch(traj),
        "settling_time_speed_s": settling_time_speed(traj),
        "overshoot_pitch_pct": overshoot_pct(traj.theta),
        "ise_pitch_rad2s": ise(traj.t, traj.theta),
        "peak_torque_Nm": peak_abs(traj.torque),
        "initial_torque_Nm": float(traj.torque[0]),
        "torque_energy_N2m2s": torque_energy(traj.t, traj.torque),
        "speed_rms_error_m_s": rms_error(traj.t, traj.xdot, ref),
        "final_pitch_error_deg": math.degrees(float(theta_end[-1])) if theta_end.size else math.nan,
        "final_speed_error_m_s": float(speed_end[-1] - ref) if speed_end.size else math.nan,
        "end_time_s": float(traj.end_time),
    }
    sm = traj.step_metrics
    out.update({k: math.nan for k in STEP_ONLY})
    if sm is not None and not traj.batched:
        out.update({k: float(sm[k]) for k in STEP_ONLY if k in sm})
        start = abs(float(traj.theta[0]))
        span = float(sm["span_s"])
        out.update(
            ise_pitch_rad2s=float(sm["ise_pitch_rad2s"]),
            peak_torque_Nm=float(sm["peak_torque_Nm"]),
            torque_energy_N2m2s=float(sm["torque_energy_N2m2s"]),
            overshoot_pitch_pct=float(sm["pitch_past_upright_rad"]) / start * 100.0
            if start > 0
            else math.nan,
            speed_rms_error_m_s=math.sqrt(float(sm["ise_speed_error_m2s"]) / span)
            if span > 0
            else math.nan,
        )
    # NaN: no contact record (a run without step metrics), not "stayed down"
    lift = out["liftoff_time_s"]
    out["lifted_off"] = math.isfinite(lift) or (
        None if math.isnan(out["min_normal_force_N"]) else False
    )
    return out
