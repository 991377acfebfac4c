"""Metrics accumulated at every integration step, whatever is recorded.

An engine feeds :class:`StepAccumulator` the state of every member at every step (and the
torque applied from that step on), so the integrals, peaks and settling times of a run do
not depend on ``record_every``: a run recorded every 50 ms has the metrics of the same run
recorded at every step. A member that falls or goes singular contributes up to its last
state (the state at its end), so its metrics cover the span it lived.

Definitions (per member, over the step grid t_k = k dt up to its end):

- integrals by the trapezoidal rule: ISE of the pitch (rad^2 s), of the speed error
  xdot - xdot_ref (m^2/s), and the integral of T^2 (N^2 m^2 s, over the steps where a torque
  was applied);
- peaks of |theta| (rad), |xdot| (m/s), |xdot - xdot_ref| (m/s), |T| (N m);
- the largest excursion of the pitch past upright on the side opposite to its start (rad,
  the numerator of the overshoot);
- 2 % settling times of the pitch (to 0) and the speed (to the reference), with the rule of
  :func:`twr.analysis.metrics.settling_time`: the band is 2 % of the initial error, or of the
  largest error when the signal starts on its target; the time of the first step after the last one
  outside the band, NaN when the last state is outside;
- the total variation of the applied torque, the sum of |T_{k+1} - T_k| (N m);
- with a ``lyapunov`` function (the controller's V, dimensionless): its largest value over its
  start value and its largest rise from one step to the next (negative when it never rises);
- with a ``contact`` function (the wheel-ground forces F_t, F_n in N of a state under the
  applied torque, :func:`twr.hardware.contact.contact_forces`): the peak friction demand |F_t|/F_n
  (inf once F_n <= 0), the smallest normal force (N) and the time of the first lift-off
  (F_n <= 0, s; NaN when the wheels stay down).

:func:`series_metrics` computes the same quantities from a sampled series (the reference
engine evaluates its dense output on the step grid), and :data:`FIELDS` lists the keys.
"""

from __future__ import annotations

import math

import numpy as np

from twr.plants.model import THETA, XDOT

__all__ = [
    "FIELDS",
    "C_FIELDS",
    "EXTRA_FIELDS",
    "BAND",
    "SPEED_BAND_M_S",
    "StepAccumulator",
    "series_metrics",
    "record_extras",
    "TrapezoidIntegral",
    "LyapunovTrack",
]

#: Half-width of the settling band as a fraction of the transient (= metrics.SETTLING_BAND).
BAND = 0.02
#: Absolute half-width of the speed's other settling band, m/s: it does not grow with the
#: excursion (2 % of a 40 m/s excursion is a 0.8 m/s band).
SPEED_BAND_M_S = 0.02

#: The integrals, peaks and settling times (libtwr's ``twr_metric`` 0-10, in this order).
C_FIELDS = (
    "ise_pitch_rad2s",
    "ise_speed_error_m2s",
    "torque_energy_N2m2s",
    "peak_pitch_rad",
    "peak_speed_m_s",
    "peak_speed_error_m_s",
    "peak_torque_Nm",
    "pitch_past_upright_rad",
    "settling_time_pitch_s",
    "settling_time_speed_s",
    "span_s",
)
#: The metrics of the Lyapunov and contact functions, the absolute speed band and the torque's
#: variation (:func:`record_extras`; libtwr's ``twr_metric`` 11-17, in this order).
EXTRA_FIELDS = (
    "lyapunov_max_ratio",
    "lyapunov_max_rise",
    "peak_friction_demand",
    "min_normal_force_N",
    "liftoff_time_s",
    "settling_time_speed_abs_s",
    "torque_total_variation_Nm",
)
#: Keys of the accumulated metrics, each an array over the members.
FIELDS = C_FIELDS + EXTRA_FIELDS


class TrapezoidIntegral:
    """Trapezoid of one signal per member over the points it is given."""

    def __init__(self, n: int):
        self.value = np.zeros(n)
        self.t_prev = np.zeros(n)
        self.f_prev = np.zeros(n)
        self.seen = np.zeros(n, dtype=bool)

    def add(self, t, mask, f):
        step = 0.5 * (t - self.t_prev) * (self.f_prev + f)
        self.value = np.where(mask & self.seen, self.value + step, self.value)
        self.t_prev = np.where(mask, t, self.t_prev)
        self.f_prev = np.where(mask, f, self.f_prev)
        self.seen |= mask


class _Settling:
    """Online 2 % settling time of one signal per member (see the module docstring), or with
    an ``absolute`` band half-width (the unit of the signal) instead."""

    def __init__(self, n: int, band: float, absolute: float | None = None):
        self.band, self.absolute = band, absolute
        self.first = np.full(n, np.nan)  # error at the first point
        self.peak = np.zeros(n)  # largest error so far
        self.settled = np.full(n, np.nan)  # time of the first point after the last outside

    def add(self, t, mask, err):
        self.first = np.where(mask & np.isnan(self.first), err, self.first)
        self.peak = np.where(mask, np.maximum(self.peak, err), self.peak)
        size = np.where(self.first > 0, self.first, self.peak)
        limit = self.band * size if self.absolute is None else self.absolute
        outside = mask & (err > limit)
        entered = mask & ~outside & np.isnan(self.settled)
        self.settled = np.where(outside, np.nan, np.where(entered, t, self.settled))


class LyapunovTrack:
    """The start, the largest value and the largest rise between consecutive counted steps of
    a Lyapunov function, per member (N)."""

    def __init__(self, n: int):
        self.start = np.full(n, np.nan)
        self.previous = np.full(n, np.nan)
        self.largest = np.full(n, np.nan)
        self.rise = np.full(n, -np.inf)

    def add(self, mask, v) -> None:
        """Count the values ``v`` (N,) of the members in ``mask`` (non-finite ones skipped)."""
        mask = mask & np.isfinite(v)
        first = mask & np.isnan(self.start)
        self.start = np.where(first, v, self.start)
        rise = np.where(np.isnan(self.previous), -np.inf, v - self.previous)
        self.rise = np.where(mask & ~first, np.maximum(self.rise, rise), self.rise)
        self.largest = np.where(mask, np.fmax(self.largest, v), self.largest)
        self.previous = np.where(mask, v, self.previous)

    def result(self) -> tuple[np.ndarray, np.ndarray]:
        """(largest over start, largest rise): NaN where there is none."""
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = np.where(self.start > 0.0, self.largest / self.start, np.nan)
        return ratio, np.where(np.isfinite(self.rise), self.rise, np.nan)


class StepAccumulator:
    """The metrics of N members, updated one step at a time (vectorised over members)."""

    def __init__(
        self,
        n: int,
        speed_ref: float,
        band: float = BAND,
        *,
        lyapunov=None,
        contact=None,
    ):
        self.n, self.speed_ref = n, float(speed_ref)
        self.lyapunov, self.contact = lyapunov, contact
        self.v = LyapunovTrack(n)
        self.demand = np.full(n, np.nan)
        self.normal_min = np.full(n, np.nan)
        self.liftoff = np.full(n, np.nan)
        self.torque_prev = np.full(n, np.nan)
        self.variation = np.zeros(n)
        self.ise_pitch, self.ise_speed, self.energy = (
            TrapezoidIntegral(n),
            TrapezoidIntegral(n),
            TrapezoidIntegral(n),
        )
        self.peaks = {k: np.zeros(n) for k in ("pitch", "speed", "speed_error", "torque")}
        self.past = np.zeros(n)
        self.start_sign = np.full(n, np.nan)
        self.pitch_settling, self.speed_settling = _Settling(n, band), _Settling(n, band)
        self.speed_settling_abs = _Settling(n, band, SPEED_BAND_M_S)
        self.span = np.zeros(n)
        self.any_state = np.zeros(n, dtype=bool)

    def _peak(self, key, mask, v):
        self.peaks[key] = np.where(mask, np.maximum(self.peaks[key], v), self.peaks[key])

    def add(self, t, mask, x, torque=None) -> None:
        """Count the states ``x`` (N, 4) at time ``t`` (s, scalar or (N,)) of the members in
        ``mask`` (N,) and, when given, the torques (N,) applied from ``t`` on. Non-finite
        states are skipped."""
        with np.errstate(invalid="ignore", over="ignore"):
            self._add(np.asarray(t, dtype=float), np.asarray(mask, dtype=bool), x, torque)

    def _add(self, t, mask, x, torque) -> None:
        mask = mask & np.all(np.isfinite(x), axis=1)
        if not np.any(mask):
            return
        theta, speed = x[:, THETA], x[:, XDOT]
        err = np.abs(speed - self.speed_ref)
        self.ise_pitch.add(t, mask, theta**2)
        self.ise_speed.add(t, mask, err**2)
        self._peak("pitch", mask, np.abs(theta))
        self._peak("speed", mask, np.abs(speed))
        self._peak("speed_error", mask, err)
        self.start_sign = np.where(
            mask & np.isnan(self.start_sign), np.sign(theta), self.start_sign
        )
        self.past = np.where(mask, np.maximum(self.past, -self.start_sign * theta), self.past)
        self.pitch_settling.add(t, mask, np.abs(theta))
        self.speed_settling.add(t, mask, err)
        self.speed_settling_abs.add(t, mask, err)
        self.span = np.where(mask, t, self.span)
        self.any_state |= mask
        if self.lyapunov is not None:
            self._add_lyapunov(mask, x)
        if torque is not None:
            torque = np.asarray(torque, dtype=float)
            tmask = mask & np.isfinite(torque)
            self.energy.add(t, tmask, torque**2)
            self._peak("torque", tmask, np.abs(torque))
            jump = np.where(np.isnan(self.torque_prev), 0.0, np.abs(torque - self.torque_prev))
            self.variation = np.where(tmask, self.variation + jump, self.variation)
            self.torque_prev = np.where(tmask, torque, self.torque_prev)
            if self.contact is not None:
                self._add_contact(t, tmask, x, torque)

    def _add_lyapunov(self, mask, x) -> None:
        self.v.add(mask, np.asarray(self.lyapunov(x), dtype=float).reshape(self.n))

    def _add_contact(self, t, mask, x, torque) -> None:
        f_t, f_n = (np.asarray(f, dtype=float).reshape(self.n) for f in self.contact(x, torque))
        down = f_n > 0.0
        demand = np.where(down, np.abs(f_t) / np.where(down, f_n, 1.0), np.inf)
        self.demand = np.where(mask, np.fmax(self.demand, demand), self.demand)
        self.normal_min = np.where(mask, np.fmin(self.normal_min, f_n), self.normal_min)
        lifted = mask & ~down & np.isnan(self.liftoff)
        self.liftoff = np.where(lifted, np.broadcast_to(t, (self.n,)), self.liftoff)

    def result(self) -> dict[str, np.ndarray]:
        """The metrics (:data:`FIELDS`) of every member; NaN for a member never counted."""
        none = ~self.any_state
        out = {
            "ise_pitch_rad2s": self.ise_pitch.value,
            "ise_speed_error_m2s": self.ise_speed.value,
            "torque_energy_N2m2s": self.energy.value,
            "peak_pitch_rad": self.peaks["pitch"],
            "peak_speed_m_s": self.peaks["speed"],
            "peak_speed_error_m_s": self.peaks["speed_error"],
            "peak_torque_Nm": np.where(self.energy.seen, self.peaks["torque"], np.nan),
            "pitch_past_upright_rad": self.past,
            "settling_time_pitch_s": self.pitch_settling.settled,
            "settling_time_speed_s": self.speed_settling.settled,
            "span_s": self.span,
        }
        out["lyapunov_max_ratio"], out["lyapunov_max_rise"] = self.v.result()
        out["peak_friction_demand"] = self.demand
        out["min_normal_force_N"] = self.normal_min
        out["liftoff_time_s"] = self.liftoff
        out["settling_time_speed_abs_s"] = self.speed_settling_abs.settled
        out["torque_total_variation_Nm"] = np.where(self.energy.seen, self.variation, np.nan)
        return {k: np.where(none, np.nan, v).astype(float) for k, v in out.items()}


def series_metrics(
    t, states, torques, speed_ref: float, band: float = BAND, *, lyapunov=None, contact=None
) -> dict:
    """The :data:`FIELDS` of one member from its series: times ``t`` (K,), states (K, 4) and
    the torques (K,) applied from each time on (NaN where none was, as at the final state).
    The same numbers as feeding the points one by one to :class:`StepAccumulator` with the
    same ``lyapunov`` and ``contact`` functions."""
    t = np.asarray(t, dtype=float)
    states = np.asarray(states, dtype=float).reshape(-1, 4)
    torques = np.asarray(torques, dtype=float)
    ok = np.all(np.isfinite(states), axis=1)
    t, states, torques = t[ok], states[ok], torques[ok]
    if t.size == 0:
        return {k: math.nan for k in FIELDS}
    theta, speed = states[:, THETA], states[:, XDOT]
    err = np.abs(speed - speed_ref)
    has_t = np.isfinite(torques)

    def trapz(y, tt):
        return float(np.sum(0.5 * np.diff(tt) * (y[1:] + y[:-1]))) if y.size > 1 else 0.0

    def settling(e):
        size = e[0] if e[0] > 0 else np.maximum.accumulate(e)
        outside = np.flatnonzero(e > band * size)
        if outside.size == 0:
            return float(t[0])
        return math.nan if outside[-1] == t.size - 1 else float(t[outside[-1] + 1])

    tq = torques[has_t]
    sign = np.sign(theta[0])
    return {
        "ise_pitch_rad2s": trapz(theta**2, t),
        "ise_speed_error_m2s": trapz(err**2, t),
        "torque_energy_N2m2s": trapz(tq**2, t[has_t]),
        "peak_pitch_rad": float(np.max(np.abs(theta))),
        "peak_speed_m_s": float(np.max(np.abs(speed))),
        "peak_speed_error_m_s": float(np.max(err)),
        "peak_torque_Nm": float(np.max(np.abs(tq))) if tq.size else math.nan,
        "pitch_past_upright_rad": float(max(0.0, np.max(-sign * theta))),
        "settling_time_pitch_s": settling(np.abs(theta)),
        "settling_time_speed_s": settling(err),
        "span_s": float(t[-1]),
        **{
            k: float(v[0])
            for k, v in record_extras(
                t, states[None], torques[None], speed_ref, lyapunov=lyapunov, contact=contact
            ).items()
        },
    }


def record_extras(t, states, torques, speed_ref: float, *, lyapunov=None, contact=None) -> dict:
    """:data:`EXTRA_FIELDS` of N members from a record at every integration step: times
    ``t`` (K,), states (N, K, 4) and the torques (N, K) applied from each step on (NaN where
    none was); the same numbers as :class:`StepAccumulator` fed those steps."""
    t = np.asarray(t, dtype=float)
    states = np.asarray(states, dtype=float)
    torques = np.asarray(torques, dtype=float)
    n = states.shape[0]
    out = {k: np.full(n, np.nan) for k in EXTRA_FIELDS}
    ok = np.all(np.isfinite(states), axis=-1)
    with np.errstate(all="ignore"):
        # the speed's settling in the absolute band: after the last counted step outside it
        outside = ok & (np.abs(states[..., XDOT] - speed_ref) > SPEED_BAND_M_S)
        k = states.shape[1]
        last_ok = k - 1 - np.argmax(ok[:, ::-1], axis=1)
        last_out = np.where(outside.any(axis=1), k - 1 - np.argmax(outside[:, ::-1], axis=1), -1)
        enter = np.where(last_out < 0, np.argmax(ok, axis=1), last_out + 1)
        settled = ok.any(axis=1) & (last_out < last_ok)
        out["settling_time_speed_abs_s"] = np.where(settled, t[np.minimum(enter, k - 1)], np.nan)
        # the torque's total variation over the steps a torque was applied (contiguous)
        has_t = ok & np.isfinite(torques)
        both = has_t[:, 1:] & has_t[:, :-1]
        steps = np.where(both, np.abs(np.diff(np.where(has_t, torques, 0.0), axis=1)), 0.0)
        out["torque_total_variation_Nm"] = np.where(has_t.any(axis=1), steps.sum(axis=1), np.nan)
        if lyapunov is not None:
            v = np.asarray(lyapunov(states), dtype=float).reshape(ok.shape)
            good = ok & np.isfinite(v)
            first = np.argmax(good, axis=1)
            v0 = v[np.arange(n), first]
            vmax = np.max(np.where(good, v, -np.inf), axis=1)
            live = good.any(axis=1) & (v0 > 0.0)
            out["lyapunov_max_ratio"] = np.where(live, vmax / np.where(live, v0, 1.0), np.nan)
            # rises between consecutive counted steps (a member's steps are contiguous)
            rise = np.where(good[:, 1:] & good[:, :-1], np.diff(v, axis=1), -np.inf)
            best = np.max(rise, axis=1) if rise.shape[1] else np.full(n, -np.inf)
            out["lyapunov_max_rise"] = np.where(np.isfinite(best), best, np.nan)
        if contact is not None:
            has = ok & np.isfinite(torques)
            f_t, f_n = (np.asarray(f, dtype=float) for f in contact(states, torques))
            down = f_n > 0.0
            demand = np.where(down, np.abs(f_t) / np.where(down, f_n, 1.0), np.inf)
            seen = has.any(axis=1)
            out["peak_friction_demand"] = np.where(
                seen, np.max(np.where(has, demand, -np.inf), axis=1), np.nan
            )
            out["min_normal_force_N"] = np.where(
                seen, np.min(np.where(has, f_n, np.inf), axis=1), np.nan
            )
            lifted = has & ~down
            out["liftoff_time_s"] = np.where(
                lifted.any(axis=1), t[np.argmax(lifted, axis=1)], np.nan
            )
    return out
