"""The reference engine of the turning loop: scipy's adaptive DOP853 per member at the spec's
tolerances, independent of the fixed-step engine (:mod:`.turning_rk4`) that it checks.

The fall and the law's singularity are terminal events. A sampled reference (a tracker) is
sampled at its instants and held over each period, one integration per period; a time
reference is evaluated in the right-hand side. The metrics come from the dense output
evaluated at every step of the grid (and at a terminal event), fed to the same accumulator as
RK4's in the same order, so a wheel that leaves the floor or slips ends the member at the same
step of the grid.
"""

from __future__ import annotations

import numpy as np

from twr.controllers.base import ControlStatus
from twr.plants import turning
from twr.plants.turning import FULL_STATE_SIZE
from twr.sim.engines.scipy_reference import dop853, terminal_events
from twr.sim.engines.turning_rk4 import accumulator, end_status
from twr.sim.turning_loop import TurningLoop, TurningResult, TurningStatus
from twr.sim.turning_metrics import FIELDS

__all__ = ["run"]

#: The ends at whose last state the law's torque is recorded.
ACTING_AT_END = (TurningStatus.COMPLETED, TurningStatus.LIFTED_OFF, TurningStatus.SLIPPED)


def run(x0: np.ndarray, spec: TurningLoop) -> TurningResult:
    """DOP853 of the turning loop ``spec`` per member of the (N, 8) full states ``x0``, sampled
    on the fixed-step output grid."""
    t_rec, n = spec.record_times, x0.shape[0]
    states = np.full((n, len(t_rec), FULL_STATE_SIZE), np.nan)
    torques = np.full((n, len(t_rec), 2), np.nan)
    saturated = np.zeros((n, len(t_rec), 2), dtype=bool)
    refs = np.full((n, len(t_rec), 2), np.nan)
    status = np.zeros(n, dtype=np.int8)
    end_time = np.zeros(n)
    metrics = {k: np.full(n, np.nan) for k in FIELDS}
    for i in range(n):
        member = _Member(spec, np.array(x0[i], dtype=float))
        member.integrate()
        member.accumulate()
        status[i], end_time[i] = member.code, member.end_time
        member.record(states[i], torques[i], saturated[i], refs[i])
        for key, value in member.metrics.items():
            metrics[key][i] = value[0]
    return TurningResult(t_rec, states, torques, saturated, refs, status, end_time, metrics)


class _Member:
    """One member's integration: its status ``code`` and ``end_time``, the solver's samples
    and the step-grid series (t, state, torques, references) of its metrics."""

    def __init__(self, spec: TurningLoop, y0: np.ndarray):
        self.spec, self.y0 = spec, y0
        self.code, self.end_time = TurningStatus.COMPLETED, spec.n_steps * spec.dt
        self.samples = []  # (t, state, references) of the output grid
        self.series = []  # (t, state, torques, references) of the step grid
        self.metrics = {}

    def law(self, xs, r):
        """(torques (K, 2), limit flags (K, 2), status (K,)) at the states (K, 8)."""
        return self.spec.torques(np.atleast_2d(xs), r[:, 0], r[:, 1])

    def end(self, code, time: float) -> None:
        self.code, self.end_time = code, time

    def integrate(self) -> None:
        spec, y = self.spec, self.y0
        r0 = _refs_at(spec, None, np.array([0.0]))
        code = int(end_status(y[None, :], spec.fall_angle)[0])
        if code == TurningStatus.COMPLETED and spec.reference.period is None:
            law_code = int(self.law(y, r0)[2][0])
            code = {ControlStatus.OK: 0, ControlStatus.SINGULAR: TurningStatus.SINGULAR}.get(
                law_code, TurningStatus.NONFINITE
            )
        if code != TurningStatus.COMPLETED:  # ended at the start
            self.end(code, 0.0)
            self.series.append((np.zeros(1), y[None, :], np.full((1, 2), np.nan), r0))
            self.samples.append((np.zeros(1), y[None, :], r0))
            return
        t_final, period = self.end_time, spec.reference.period
        bounds = (
            [0.0, t_final]
            if period is None
            else list(np.arange(0, spec.n_steps + 1, spec.hold_steps) * spec.dt)
        )
        if bounds[-1] < t_final - 1e-12:
            bounds.append(t_final)
        reference = spec.reference.start(1)
        for seg, (t0, t1) in enumerate(zip(bounds[:-1], bounds[1:], strict=True)):
            held = None
            if period is not None:
                sample = reference.sample(t0, y[None, :])
                held = np.array([[sample.speed[0], sample.yaw_rate[0]]])
                if sample.done[0]:
                    self.end(TurningStatus.ARRIVED, t0)
                    self.series.append((np.array([t0]), y[None, :], np.full((1, 2), np.nan), held))
                    self.samples.append((np.array([t0]), y[None, :], held))
                    return
            y = self._segment(y, t0, t1, held, last=seg == len(bounds) - 2)
            if y is None:
                return

    def _segment(self, y, t0: float, t1: float, held, last: bool):
        """One integration over [t0, t1]; the state at t1, or None when the member ended."""
        spec = self.spec

        def rhs(t, s):
            r = _refs_at(spec, held, np.array([t]))
            tau = self.law(s, r)[0][0]
            return turning.derivatives(spec.params, s, tau[0], tau[1])

        t_rec = spec.record_times
        done = self.samples[-1][0][-1] if self.samples else -1.0
        mask = (t_rec >= t0 - 1e-12) & (t_rec <= t1 + 1e-12) & (t_rec > done + 1e-12)
        sol = dop853(rhs, t0, t1, y, t_rec[mask], spec.rtol, spec.atol, self._events())
        fired = [k for k, te in enumerate(sol.t_events) if te.size]
        t_end = float(sol.t_events[fired[0]][0]) if fired else t1
        if sol.sol is not None and sol.status >= 0:
            self._grid(sol, t0, t_end, held, include_end=last and not fired)
        sol_t = np.asarray(sol.t, dtype=float)
        sol_y = np.asarray(sol.y, dtype=float).reshape(FULL_STATE_SIZE, sol_t.size).T
        if sol_t.size:
            self.samples.append((sol_t, sol_y, _refs_at(spec, held, sol_t)))
        if fired:
            y_event = sol.y_events[fired[0]][0]
            r = _refs_at(spec, held, np.array([t_end]))
            self.series.append((np.array([t_end]), y_event[None, :], np.full((1, 2), np.nan), r))
            self.end(TurningStatus.FELL if fired[0] == 0 else TurningStatus.SINGULAR, t_end)
            return None
        y_end = sol.sol(t1) if sol.sol is not None and sol.status == 0 else None
        if y_end is None or not np.all(np.isfinite(y_end)):
            self.end(TurningStatus.NONFINITE, float(sol_t[-1]) if sol_t.size else t0)
            return None
        return np.array(y_end, dtype=float)

    def _events(self) -> list:
        margin = getattr(self.spec.controller, "singularity_margin", None)
        return terminal_events(self.spec.fall_angle, margin)

    def _grid(self, sol, t0: float, t_end: float, held, include_end: bool) -> None:
        """The dense output at every step of the grid in [t0, t_end) (and t_end itself at the
        horizon)."""
        dt = self.spec.dt
        tk = np.arange(round(t0 / dt), int(np.floor(t_end / dt + 1e-9)) + 1) * dt
        tk = tk if include_end else tk[tk < t_end - 1e-12]
        if tk.size:
            xs = sol.sol(tk).T
            r = _refs_at(self.spec, held, tk)
            self.series.append((tk, xs, self.law(xs, r)[0], r))

    def accumulate(self) -> None:
        """Feed the step-grid series to the accumulator in order; a wheel off the floor or
        slipping ends the member at that step."""
        acc = accumulator(self.spec, 1)
        ts, xs, taus, rs = (np.concatenate(c) for c in zip(*self.series, strict=True))
        for j in range(len(ts)):
            torque = None if np.isnan(taus[j, 0]) else taus[j : j + 1]
            lifted, slipped = acc.add(ts[j], np.ones(1, bool), xs[j : j + 1], torque, rs[j : j + 1])
            if self.spec.end_at_contact_loss and (lifted[0] or slipped[0]):
                self.end(
                    TurningStatus.LIFTED_OFF if lifted[0] else TurningStatus.SLIPPED, float(ts[j])
                )
                break
        self.metrics = acc.result()

    def record(self, states, torques, saturated, refs) -> None:
        """The solver's samples up to the member's end into its rows of the output grid."""
        t_rec = self.spec.record_times
        ts, ys, rs = (np.concatenate(c) for c in zip(*self.samples, strict=True))
        keep = ts <= self.end_time + 1e-12
        ts, ys, rs = ts[keep], ys[keep], rs[keep]
        idx = np.searchsorted(t_rec, ts - 1e-12)
        on_grid = (idx < len(t_rec)) & np.isclose(
            t_rec[np.minimum(idx, len(t_rec) - 1)], ts, atol=1e-9
        )
        idx, ys, rs = idx[on_grid], ys[on_grid], rs[on_grid]
        states[idx], refs[idx] = ys, rs
        tau, sat, _ = self.law(ys, rs) if len(ys) else (np.zeros((0, 2)),) * 3
        # the law acts at the last state of a run that reached its horizon or left the model
        # there (as in RK4); not at the state of a fall, a singularity or an arrival
        live = t_rec[idx] < self.end_time - 1e-12
        if self.code in ACTING_AT_END:
            live = np.ones(len(idx), dtype=bool)
        torques[idx[live]], saturated[idx[live]] = tau[live], sat[live]


def _refs_at(spec: TurningLoop, held, times) -> np.ndarray:
    """The references (K, 2) at the times (K,): the held sample, or the time reference's."""
    if held is not None:
        return np.repeat(held, len(times), axis=0)
    return np.array([spec.reference.at(float(t)) for t in times]).reshape(len(times), 2)
