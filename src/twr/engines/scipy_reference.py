"""The reference engine: scipy's adaptive DOP853 per member at tight tolerances.

Independent of the fixed-step engines (a different integrator, with the fall and the LFB's
singularity as terminal events), it is what their accuracy is measured against.
"""

from __future__ import annotations

import warnings

import numpy as np
from scipy.integrate import solve_ivp

from ..controllers.base import ControlStatus
from ..loop import EngineResult, LoopSpec, SimStatus, sim_status, terminal_status
from ..model import STATE_SIZE, THETA, dynamics
from ..sensing import DelayLine
from ..stepmetrics import FIELDS, series_metrics
from .observers import step_observers

__all__ = ["run"]


def run(x0: np.ndarray, spec: LoopSpec) -> EngineResult:
    """DOP853 of the closed loop ``spec`` per member of the (N, 4) physical states ``x0``,
    at the spec's ``rtol``/``atol``, sampled on the fixed-step output grid; its metrics from
    the dense output evaluated at every step of the grid (and at a terminal event)."""
    params, controller, plant = spec.params, spec.controller, spec.plant
    speed_ref, hold_steps, fall_angle = spec.speed_ref, spec.hold_steps, spec.fall_angle
    rtol, atol, dt = spec.rtol, spec.atol, spec.dt
    t_rec = spec.record_times
    n_rec = len(t_rec)
    t_final = spec.n_steps * dt
    n = x0.shape[0]
    states = np.full((n, n_rec, STATE_SIZE), np.nan)
    torques = np.full((n, n_rec), np.nan)
    saturated = np.zeros((n, n_rec), dtype=bool)
    status = np.full(n, SimStatus.COMPLETED, dtype=np.int8)
    end_time = np.full(n, t_final)
    step_metrics = {k: np.full(n, np.nan) for k in FIELDS}

    def torques_at(xs):
        return spec.saturate(controller(xs, speed_ref).torque)[0]

    def law(state):
        out = controller(state[None, :], speed_ref)
        torque, sat = spec.saturate(out.torque)
        return float(torque[0]), bool(sat[0]), int(out.status[0])

    def fall_event(_t, y):
        return fall_angle - abs(y[THETA])

    fall_event.terminal = True
    events = [fall_event]
    margin = getattr(controller, "singularity_margin", None)
    if margin is not None and hold_steps is None:

        def singular_event(_t, y):
            return float(margin(y))

        singular_event.terminal = True
        events.append(singular_event)

    segment = t_final if hold_steps is None else hold_steps * dt
    n_segments = int(round(t_final / segment))
    sensor = spec.sensor
    if sensor is not None:
        noise = sensor.noise(n, spec.n_steps // hold_steps + 1)
    for i in range(n):
        y = x0[i].copy()
        code = int(terminal_status(y[None, :], fall_angle)[0])
        if code == SimStatus.COMPLETED and hold_steps is None and sensor is None:
            code = sim_status(law(y)[2])  # a start where the law is singular, as in RK4
        t0 = 0.0
        states[i, 0] = y  # the first sample is the start, as in RK4, however the run ends
        if code != SimStatus.COMPLETED:  # ended at the start
            end_time[i] = 0.0
        ts, ys, held_torque, held_sat = [], [], [], []
        fine = []  # (t, states, torques) on the step grid, for the metrics
        if sensor is not None:
            delay_line = DelayLine(sensor.delay_periods, (0.0, False, int(ControlStatus.OK)))
        for seg in range(n_segments):
            if code != SimStatus.COMPLETED:
                break
            t1 = t_final if seg == n_segments - 1 else (seg + 1) * segment
            if hold_steps is None:

                def rhs(_t, s):
                    return dynamics(params, s, law(s)[0], plant)
            else:
                if sensor is None:
                    held, sat, ctrl = law(y)
                else:
                    held, sat, ctrl = delay_line.push(law(y + noise[i, seg]))
                if ctrl != ControlStatus.OK:
                    code = sim_status(ctrl)
                    end_time[i] = t0
                    fine.append((np.array([t0]), y[None, :], np.array([np.nan])))
                    break

                def rhs(_t, s, held=held):
                    return dynamics(params, s, held, plant)

            mask = (t_rec >= t0 - 1e-12) & (t_rec <= t1 + 1e-12)
            if ts:
                mask &= t_rec > ts[-1][-1] + 1e-12
            with np.errstate(all="ignore"), warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)  # a blow-up ends as NONFINITE
                sol = solve_ivp(
                    rhs,
                    (t0, t1),
                    y,
                    method="DOP853",
                    t_eval=np.clip(t_rec[mask], t0, t1),
                    rtol=rtol,
                    atol=atol,
                    events=events,
                    dense_output=True,
                )
            fired = [k for k, te in enumerate(sol.t_events) if te.size]
            if sol.sol is not None and sol.status >= 0:  # a failed run has no dense output
                t_end = float(sol.t_events[fired[0]][0]) if fired else t1
                tk = np.arange(round(t0 / dt), int(np.floor(t_end / dt + 1e-9)) + 1) * dt
                last = seg == n_segments - 1 and not fired
                tk = tk[tk < t_end - 1e-12] if not last else tk
                if tk.size:
                    xs = sol.sol(tk).T
                    tq = torques_at(xs) if hold_steps is None else np.full(tk.size, held)
                    fine.append((tk, xs, tq))
                if fired:
                    y_ev = sol.y_events[fired[0]][0]
                    fine.append((np.array([t_end]), y_ev[None, :], np.array([np.nan])))
            # a failed first step leaves lists: the same arrays, empty
            sol_t = np.asarray(sol.t, dtype=float)
            sol_y = np.asarray(sol.y, dtype=float).reshape(STATE_SIZE, sol_t.size)
            if sol_t.size:
                ts.append(sol_t)
                ys.append(sol_y.T)
                if hold_steps is not None:
                    held_torque.append(np.full(sol_t.size, held))
                    held_sat.append(np.full(sol_t.size, sat))
            if sol.status == 1:  # a terminal event
                code = SimStatus.FELL if fired[0] == 0 else SimStatus.SINGULAR
                end_time[i] = float(sol.t_events[fired[0]][0])
                break
            # the state at t1 (from the dense output when no sample fell in this segment)
            y_end = sol_y[:, -1] if sol_t.size and sol_t[-1] == t1 else None
            if y_end is None and sol.sol is not None and sol.status == 0:
                y_end = sol.sol(t1)
            if sol.status < 0 or y_end is None or not np.all(np.isfinite(y_end)):
                code = SimStatus.NONFINITE
                end_time[i] = float(sol_t[-1]) if sol_t.size else t0
                break
            y = np.array(y_end, dtype=float)
            t0 = t1
        status[i] = code
        if fine:
            m = series_metrics(
                *(np.concatenate(c) for c in zip(*fine, strict=True)),
                speed_ref,
                **step_observers(spec),
            )
            for k in FIELDS:
                step_metrics[k][i] = m[k]
        if ts:
            yy = np.concatenate(ys)
            idx = np.searchsorted(t_rec, np.concatenate(ts) - 1e-12)
            states[i, idx] = yy
            if hold_steps is None:
                for j, s in zip(idx, yy, strict=True):
                    torques[i, j], saturated[i, j], _ = law(s)
            else:
                torques[i, idx] = np.concatenate(held_torque)
                saturated[i, idx] = np.concatenate(held_sat)
    return EngineResult(t_rec, states, torques, saturated, status, end_time, step_metrics)
