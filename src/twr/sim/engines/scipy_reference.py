"""The reference engine: scipy's adaptive DOP853 per member at tight tolerances.

Independent of the fixed-step engines (a different integrator, with the fall and the LFB's
singularity as terminal events), it is what their accuracy is measured against. A push
(``spec.push``) ends a segment at its time and the next one starts from the jumped state.
"""

from __future__ import annotations

import warnings

import numpy as np
from scipy.integrate import solve_ivp

from twr.controllers.base import ControlStatus
from twr.hardware.sensing import DelayLine
from twr.plants.model import STATE_SIZE, THETA, dynamics
from twr.sim.engines.observers import step_observers
from twr.sim.loop import EngineResult, LoopSpec, SimStatus, sim_status, terminal_status
from twr.sim.stepmetrics import FIELDS, series_metrics

__all__ = ["run", "dop853", "terminal_events"]


def run(x0: np.ndarray, spec: LoopSpec) -> EngineResult:
    """DOP853 of the closed loop ``spec`` per member of the (N, 4) physical states ``x0``,
    at the spec's ``rtol``/``atol``, sampled on the fixed-step output grid; its metrics from
    the dense output evaluated at every step of the grid (and at a terminal event)."""
    loop = _Loop(spec)
    t_rec = spec.record_times
    n_rec, n = len(t_rec), x0.shape[0]
    states = np.full((n, n_rec, STATE_SIZE), np.nan)
    torques = np.full((n, n_rec), np.nan)
    saturated = np.zeros((n, n_rec), dtype=bool)
    status = np.full(n, SimStatus.COMPLETED, dtype=np.int8)
    end_time = np.full(n, loop.t_final)
    step_metrics = {k: np.full(n, np.nan) for k in FIELDS}
    noise = (
        None if spec.sensor is None else spec.sensor.noise(n, spec.n_steps // spec.hold_steps + 1)
    )
    start = x0 if spec.push_step != 0 else spec.pushed(x0)  # a push at t = 0 is in the start
    for i in range(n):
        member = _integrate_member(loop, start[i], None if noise is None else noise[i])
        status[i], end_time[i] = member.code, member.end_time
        states[i, 0] = start[i]  # the first sample is the start, as in RK4, however it ends
        if member.fine:
            fine = (np.concatenate(c) for c in zip(*member.fine, strict=True))
            m = series_metrics(*fine, spec.speed_ref, **step_observers(spec))
            for k in FIELDS:
                step_metrics[k][i] = m[k]
        if member.ts:
            _record(loop, member, states[i], torques[i], saturated[i])
    return EngineResult(t_rec, states, torques, saturated, status, end_time, step_metrics)


class _Loop:
    """The closed loop of a spec as each member's integration needs it: the law with the
    torque limit, the terminal events and the segments of the held torque."""

    def __init__(self, spec: LoopSpec):
        self.spec = spec
        self.t_rec = spec.record_times
        self.t_final = spec.n_steps * spec.dt
        self.segment = self.t_final if spec.hold_steps is None else spec.hold_steps * spec.dt
        self.n_segments = int(round(self.t_final / self.segment))
        self.events = self._events()

    def torques_at(self, xs):
        spec = self.spec
        return spec.saturate(spec.controller(xs, spec.speed_ref).torque)[0]

    def law(self, state):
        out = self.spec.controller(state[None, :], self.spec.speed_ref)
        torque, sat = self.spec.saturate(out.torque)
        return float(torque[0]), bool(sat[0]), int(out.status[0])

    def _events(self) -> list:
        margin = getattr(self.spec.controller, "singularity_margin", None)
        return terminal_events(
            self.spec.fall_angle, margin if self.spec.hold_steps is None else None
        )


def dop853(rhs, t0: float, t1: float, y, t_eval, rtol: float, atol: float, events):
    """solve_ivp's DOP853 of ``rhs`` over [t0, t1] (s) from ``y``, sampled at ``t_eval``
    (clipped into the span), with a dense output and the terminal ``events``; a blow-up is not
    a warning (its caller ends the member NONFINITE)."""
    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        return solve_ivp(
            rhs,
            (t0, t1),
            y,
            method="DOP853",
            t_eval=np.clip(t_eval, t0, t1),
            rtol=rtol,
            atol=atol,
            events=events,
            dense_output=True,
        )


def terminal_events(fall_angle: float, margin=None) -> list:
    """solve_ivp's terminal events: the fall (|theta| reaches ``fall_angle``, rad, first) and,
    with the law's ``margin(state)`` function, its singularity guard (the margin reaching 0)."""

    def fall_event(_t, y):
        return fall_angle - abs(y[THETA])

    fall_event.terminal = True
    events = [fall_event]
    if margin is not None:

        def singular_event(_t, y):
            return float(margin(y))

        singular_event.terminal = True
        events.append(singular_event)
    return events


class _Member:
    """One member's run: its status ``code`` and ``end_time`` (s), the solver's samples
    (``ts``, ``ys``, and the held torque and limit flag of each), and ``fine``, the (t,
    states, torques) on the step grid for the metrics."""

    def __init__(self, t_final: float):
        self.code = SimStatus.COMPLETED
        self.end_time = t_final
        self.ts, self.ys, self.held_torque, self.held_sat, self.fine = [], [], [], [], []

    def end(self, code, time: float) -> None:
        self.code, self.end_time = code, time


def _integrate_member(loop: _Loop, y0: np.ndarray, noise) -> _Member:
    """DOP853 of one member from ``y0`` segment by segment (one segment, or one per control
    period with the torque held), until the horizon or its end."""
    spec, member = loop.spec, _Member(loop.t_final)
    y = y0.copy()
    code = int(terminal_status(y[None, :], spec.fall_angle)[0])
    if code == SimStatus.COMPLETED and spec.hold_steps is None and spec.sensor is None:
        code = sim_status(loop.law(y)[2])  # a start where the law is singular, as in RK4
    if code != SimStatus.COMPLETED:  # ended at the start
        member.end(code, 0.0)
        return member
    t0 = 0.0
    if spec.sensor is not None:
        delay_line = DelayLine(spec.sensor.delay_periods, (0.0, False, int(ControlStatus.OK)))
    push_time = None if spec.push is None or spec.push_step == 0 else spec.push.time
    for seg in range(loop.n_segments):
        t1 = loop.t_final if seg == loop.n_segments - 1 else (seg + 1) * loop.segment
        last = seg == loop.n_segments - 1
        if push_time is not None and abs(push_time - t0) < 1e-12:  # before the law samples
            y = spec.pushed(y)
        held = sat = None
        if spec.hold_steps is not None:
            if spec.sensor is None:
                held, sat, ctrl = loop.law(y)
            else:
                held, sat, ctrl = delay_line.push(loop.law(y + noise[seg]))
            if ctrl != ControlStatus.OK:
                member.end(sim_status(ctrl), t0)
                member.fine.append((np.array([t0]), y[None, :], np.array([np.nan])))
                break
        if push_time is not None and t0 + 1e-12 < push_time < t1 - 1e-12:  # split at it
            y = _segment(loop, member, y, t0, push_time, False, held, sat, open_end=True)
            if y is None:
                break
            y, t0 = spec.pushed(y), push_time
        y = _segment(loop, member, y, t0, t1, last, held, sat)
        if y is None:
            break
        t0 = t1
    return member


def _segment(
    loop: _Loop, member: _Member, y, t0: float, t1: float, last: bool, held, sat, open_end=False
):
    """One segment [t0, t1] from ``y`` (with the torque ``held``, or the law at every
    evaluation when None): its samples and step-grid values added to ``member``; the state at
    t1, or None when the member ended in it. ``last``: the run's last segment (its end is a
    step of the grid); ``open_end``: t1 is not sampled (a push strikes there, and the
    sample at t1 is the state after it)."""
    spec, t_rec = loop.spec, loop.t_rec
    params, plant = spec.params, spec.plant
    if held is None:

        def rhs(_t, s):
            return dynamics(params, s, loop.law(s)[0], plant)
    else:

        def rhs(_t, s):
            return dynamics(params, s, held, plant)

    mask = (t_rec >= t0 - 1e-12) & (t_rec < t1 - 1e-12 if open_end else t_rec <= t1 + 1e-12)
    if member.ts:
        mask &= t_rec > member.ts[-1][-1] + 1e-12
    sol = dop853(rhs, t0, t1, y, t_rec[mask], spec.rtol, spec.atol, loop.events)
    fired = [k for k, te in enumerate(sol.t_events) if te.size]
    if sol.sol is not None and sol.status >= 0:  # a failed run has no dense output
        _step_grid(loop, member, sol, fired, t0, t1, last, held)
    # a failed first step leaves lists: the same arrays, empty
    sol_t = np.asarray(sol.t, dtype=float)
    sol_y = np.asarray(sol.y, dtype=float).reshape(STATE_SIZE, sol_t.size)
    if sol_t.size:
        member.ts.append(sol_t)
        member.ys.append(sol_y.T)
        if held is not None:
            member.held_torque.append(np.full(sol_t.size, held))
            member.held_sat.append(np.full(sol_t.size, sat))
    if sol.status == 1:  # a terminal event
        code = SimStatus.FELL if fired[0] == 0 else SimStatus.SINGULAR
        member.end(code, float(sol.t_events[fired[0]][0]))
        return None
    # the state at t1 (from the dense output when no sample fell in this segment)
    y_end = sol_y[:, -1] if sol_t.size and sol_t[-1] == t1 else None
    if y_end is None and sol.sol is not None and sol.status == 0:
        y_end = sol.sol(t1)
    if sol.status < 0 or y_end is None or not np.all(np.isfinite(y_end)):
        member.end(SimStatus.NONFINITE, float(sol_t[-1]) if sol_t.size else t0)
        return None
    return np.array(y_end, dtype=float)


def _step_grid(loop: _Loop, member: _Member, sol, fired, t0, t1, last_segment, held) -> None:
    """The dense output of a segment at every step of the grid in it (and at a terminal
    event), for the metrics."""
    dt = loop.spec.dt
    t_end = float(sol.t_events[fired[0]][0]) if fired else t1
    tk = np.arange(round(t0 / dt), int(np.floor(t_end / dt + 1e-9)) + 1) * dt
    last = last_segment and not fired
    tk = tk[tk < t_end - 1e-12] if not last else tk
    if tk.size:
        xs = sol.sol(tk).T
        tq = loop.torques_at(xs) if held is None else np.full(tk.size, held)
        member.fine.append((tk, xs, tq))
    if fired:
        y_ev = sol.y_events[fired[0]][0]
        member.fine.append((np.array([t_end]), y_ev[None, :], np.array([np.nan])))


def _record(loop: _Loop, member: _Member, states, torques, saturated) -> None:
    """A member's solver samples into its rows of the output grid."""
    yy = np.concatenate(member.ys)
    idx = np.searchsorted(loop.t_rec, np.concatenate(member.ts) - 1e-12)
    states[idx] = yy
    if loop.spec.hold_steps is None:
        for j, s in zip(idx, yy, strict=True):
            torques[j], saturated[j], _ = loop.law(s)
    else:
        torques[idx] = np.concatenate(member.held_torque)
        saturated[idx] = np.concatenate(member.held_sat)
