"""Closed-loop simulation of the dimensional plant (eqs. 1-2) under a controller.

One keyword-only :func:`simulate` composes plant, controller, torque saturation, sampling and
logging for a batch of initial states, with two integrators of known relation:

- ``method="rk4"``: classical fixed-step Runge-Kutta, vectorised over the batch (engine
  ``"numpy"``, the readable reference; the C library repeats its operation order);
- ``method="reference"``: scipy's adaptive DOP853 per member at tight tolerances.

A member ends with a status: COMPLETED (reached t_final), FELL (|theta| reached the fall
angle), SINGULAR (the controller reported its singularity), NONFINITE (NaN or inf). One
member ending never stops the others; samples after a member's end are NaN.
"""

from __future__ import annotations

import csv
import math
from dataclasses import asdict, dataclass, field
from enum import IntEnum
from pathlib import Path

import numpy as np

from .controllers.base import Controller, ControlStatus
from .model import STATE_SIZE, THETA, THETADOT, XDOT, X, dynamics
from .params import RobotParams
from .sensing import DelayLine, SensorModel

__all__ = ["SimStatus", "Trajectory", "simulate", "STATUS_MESSAGES", "load_npz", "METHODS"]

METHODS = ("rk4", "reference")
ENGINES = ("auto", "numpy", "c")


class SimStatus(IntEnum):
    """How a simulated member ended (same codes as the C library)."""

    COMPLETED = 0
    FELL = 1
    SINGULAR = 2
    NONFINITE = 3


STATUS_MESSAGES = {
    SimStatus.COMPLETED: "completed: reached t_final",
    SimStatus.FELL: "fell: |theta| reached the fall angle",
    SimStatus.SINGULAR: "singular: the control law reached its singularity guard",
    SimStatus.NONFINITE: "non-finite: state or torque became NaN or infinite",
}


@dataclass
class Trajectory:
    """Result of :func:`simulate`.

    For a batch of N initial states the arrays have a leading member axis; for a single
    initial state (a 1-D input) that axis is absent.

    Attributes
    ----------
    t : array (K,)
        Sample times, s.
    state : array ([N,] K, 4)
        Physical state at the samples (layout of :mod:`twr.model`); NaN after a member's end.
    torque : array ([N,] K)
        Torque applied from each sample on (after saturation), N m.
    lyapunov : array ([N,] K)
        The controller's Lyapunov function at the samples (V1 for the LFB), dimensionless.
    saturated : array ([N,] K) of bool
        Whether the torque limit was active at the sample.
    status : int or array (N,)
        :class:`SimStatus` code of each member.
    message : str or list of str
        Human-readable reason of each member's end, with the time.
    end_time : float or array (N,)
        Time of each member's last valid sample, s.
    meta : dict
        What produced it: controller, method, dt, speed reference, torque limit...
    """

    t: np.ndarray
    state: np.ndarray
    torque: np.ndarray
    lyapunov: np.ndarray
    saturated: np.ndarray
    status: np.ndarray | int
    message: list[str] | str
    end_time: np.ndarray | float
    meta: dict = field(default_factory=dict)

    @property
    def batched(self) -> bool:
        return self.state.ndim == 3

    def __len__(self) -> int:
        return self.state.shape[0] if self.batched else 1

    def __getitem__(self, i: int) -> Trajectory:
        """One member of a batch, as a single trajectory."""
        if not self.batched:
            raise TypeError("a single trajectory has no members to index")
        return Trajectory(
            t=self.t,
            state=self.state[i],
            torque=self.torque[i],
            lyapunov=self.lyapunov[i],
            saturated=self.saturated[i],
            status=int(self.status[i]),
            message=self.message[i],
            end_time=float(self.end_time[i]),
            meta=self.meta,
        )

    @property
    def V1(self):
        """The LFB's V1 along the trajectory (the same array as :attr:`lyapunov`)."""
        return self.lyapunov

    # Named views of the state columns.
    @property
    def x(self):
        return self.state[..., X]

    @property
    def xdot(self):
        return self.state[..., XDOT]

    @property
    def theta(self):
        return self.state[..., THETA]

    @property
    def thetadot(self):
        return self.state[..., THETADOT]

    def to_npz(self, path: str | Path) -> None:
        """Save every array and the metadata (as strings) in one ``.npz``."""
        np.savez_compressed(
            path,
            t=self.t,
            state=self.state,
            torque=self.torque,
            lyapunov=self.lyapunov,
            saturated=self.saturated,
            status=np.asarray(self.status),
            message=np.asarray(self.message),
            end_time=np.asarray(self.end_time),
            meta_keys=np.asarray(list(self.meta), dtype=str),
            meta_values=np.asarray([repr(v) for v in self.meta.values()], dtype=str),
        )

    def to_csv(self, path: str | Path) -> None:
        """Save the samples as CSV with units in the header (a ``member`` column for batches)."""
        header = [
            "t_s",
            "x_m",
            "xdot_m_s",
            "theta_rad",
            "thetadot_rad_s",
            "torque_Nm",
            "V1",
            "saturated",
        ]
        members = [self] if not self.batched else [self[i] for i in range(len(self))]
        with open(path, "w", newline="") as fh:
            writer = csv.writer(fh)
            writer.writerow((["member"] if self.batched else []) + header)
            for k, m in enumerate(members):
                for j in range(len(self.t)):
                    row = [
                        repr(float(self.t[j])),
                        *(repr(float(v)) for v in m.state[j]),
                        repr(float(m.torque[j])),
                        repr(float(m.lyapunov[j])),
                        int(m.saturated[j]),
                    ]
                    writer.writerow(([k] if self.batched else []) + row)


def load_npz(path: str | Path) -> Trajectory:
    """Read a trajectory written by :meth:`Trajectory.to_npz` (metadata come back as strings)."""
    with np.load(path) as data:
        status = data["status"]
        message = data["message"]
        end_time = data["end_time"]
        single = status.ndim == 0
        return Trajectory(
            t=data["t"],
            state=data["state"],
            torque=data["torque"],
            lyapunov=data["lyapunov"],
            saturated=data["saturated"],
            status=int(status) if single else status,
            message=str(message) if single else [str(m) for m in message],
            end_time=float(end_time) if single else end_time,
            meta=dict(zip(data["meta_keys"].tolist(), data["meta_values"].tolist(), strict=True)),
        )


def _check_positive(name: str, value, unit: str) -> float:
    try:
        number = float(value)
    except (TypeError, ValueError):
        number = math.nan
    if not (math.isfinite(number) and number > 0):
        raise ValueError(f"{name} must be a finite number > 0 {unit}; got {value!r}")
    return number


def _saturate(torque, torque_limit):
    if torque_limit is None:
        return torque, np.zeros(np.shape(torque), dtype=bool)
    return np.clip(torque, -torque_limit, torque_limit), np.abs(torque) > torque_limit


def simulate(
    *,
    params: RobotParams,
    controller: Controller,
    initial_state,
    t_final: float,
    dt: float = 1e-3,
    speed_ref: float = 0.0,
    torque_limit: float | None = None,
    control_period: float | None = None,
    sensor: SensorModel | None = None,
    method: str = "rk4",
    engine: str = "auto",
    threads: int = 1,
    record_every: int = 1,
    fall_angle: float = math.pi / 2,
    rtol: float = 1e-10,
    atol: float = 1e-12,
) -> Trajectory:
    """Simulate the closed loop from one or many initial states.

    Parameters
    ----------
    params : RobotParams
        The plant (it may differ from the robot the controller was designed for).
    controller : Controller
        Any controller of :mod:`twr.controllers`.
    initial_state : array (4,) or (N, 4)
        Physical initial state(s) (x m, xdot m/s, theta rad, thetadot rad/s).
    t_final : float
        Horizon, s.
    dt : float
        RK4 step, and the sampling interval of the output (times ``record_every``), s.
    speed_ref : float
        Desired forward speed, m/s.
    torque_limit : float, optional
        Symmetric wheel-torque limit |T| <= torque_limit, N m; None for unlimited.
    control_period : float, optional
        Period of a sampled controller with zero-order hold, s, a multiple of ``dt``; None
        evaluates the law continuously (at every RK4 stage).
    sensor : SensorModel, optional
        Measurement noise and transport delay of the sampled controller
        (:mod:`twr.sensing`); needs ``control_period``. Runs on the numpy engine.
    method : {"rk4", "reference"}
        Fixed-step RK4, or scipy DOP853 with ``rtol``/``atol`` (output on the same grid).
    engine : {"auto", "numpy", "c"}
        Implementation of the fixed-step method: ``"c"`` is libtwr (the fast path; LFB and
        LQR controllers only), ``"numpy"`` the readable reference, ``"auto"`` (default) C
        when it supports the controller and numpy otherwise. Both give the same
        trajectories (same operation order, to about 1e-12).
    threads : int
        Threads of the C engine (results do not depend on it).
    record_every : int
        Keep every ``record_every``-th step in the output.
    fall_angle : float
        |theta| at which the robot has fallen, rad (default 90 degrees).

    Returns
    -------
    Trajectory
    """
    t_final = _check_positive("t_final", t_final, "s")
    dt = _check_positive("dt", dt, "s")
    if dt > t_final:
        raise ValueError(f"dt must be at most t_final = {t_final} s; got {dt}")
    if method not in METHODS:
        raise ValueError(f"method must be one of {METHODS}; got {method!r}")
    if engine not in ENGINES:
        raise ValueError(f"engine must be one of {ENGINES}; got {engine!r}")
    if torque_limit is not None:
        torque_limit = _check_positive("torque_limit", torque_limit, "N m")
    if not math.isfinite(float(speed_ref)):
        raise ValueError(f"speed_ref must be a finite number (m/s); got {speed_ref!r}")
    if not (isinstance(record_every, int | np.integer) and record_every >= 1):
        raise ValueError(f"record_every must be an integer >= 1; got {record_every!r}")
    fall_angle = _check_positive("fall_angle", fall_angle, "rad")
    n_steps = int(round(t_final / dt))
    hold_steps = None
    if control_period is not None:
        control_period = _check_positive("control_period", control_period, "s")
        hold_steps = int(round(control_period / dt))
        if hold_steps < 1 or not math.isclose(hold_steps * dt, control_period, rel_tol=1e-9):
            raise ValueError(
                f"control_period must be a positive multiple of dt = {dt} s; got {control_period}"
            )

    if sensor is not None and hold_steps is None:
        raise ValueError("sensor needs a sampled controller: give control_period (s)")
    if sensor is not None and not isinstance(sensor, SensorModel):
        raise ValueError(f"sensor must be a twr.sensing.SensorModel; got {sensor!r}")

    x0 = np.asarray(initial_state, dtype=float)
    single = x0.ndim == 1
    x0 = np.atleast_2d(x0)
    if x0.ndim != 2 or x0.shape[1] != STATE_SIZE:
        raise ValueError(
            f"initial_state must have shape (4,) or (N, 4); got {np.shape(initial_state)}"
        )

    settings = dict(
        params=params,
        controller=controller,
        speed_ref=float(speed_ref),
        torque_limit=torque_limit,
        hold_steps=hold_steps,
        fall_angle=fall_angle,
    )
    if sensor is not None:
        n_instants = n_steps // hold_steps + 1
        feedback = dict(noise=sensor.noise(x0.shape[0], n_instants), delay=sensor.delay_periods)
    else:
        feedback = None
    if method == "rk4":
        engine = _resolve_engine(engine, controller, feedback is not None)
        if engine == "c":
            from . import cengine

            result = cengine.rk4_batch(x0, dt, n_steps, record_every, threads=threads, **settings)
        else:
            result = _rk4_batch(x0, dt, n_steps, record_every, feedback=feedback, **settings)
    else:
        result = _reference_batch(
            x0, dt, n_steps, record_every, rtol=rtol, atol=atol, feedback=feedback, **settings
        )
    t, states, torques, saturated, status, end_time = result

    with np.errstate(invalid="ignore", over="ignore"):
        lyap = np.asarray(controller.lyapunov(states, float(speed_ref)), dtype=float)
    lyap = np.where(np.isnan(states[..., THETA]), np.nan, lyap)
    messages = [
        f"{STATUS_MESSAGES[SimStatus(s)]} (t = {e:.4g} s)"
        for s, e in zip(status, end_time, strict=True)
    ]
    meta = dict(
        controller=getattr(controller, "name", type(controller).__name__),
        method=method,
        engine=engine if method == "rk4" else "scipy",
        dt=dt,
        t_final=t_final,
        speed_ref=float(speed_ref),
        torque_limit=torque_limit,
        control_period=control_period,
        sensor=None if sensor is None else asdict(sensor),
        fall_angle=fall_angle,
        params=params.to_dict(),
    )
    traj = Trajectory(
        t=t,
        state=states,
        torque=torques,
        lyapunov=lyap,
        saturated=saturated,
        status=status,
        message=messages,
        end_time=end_time,
        meta=meta,
    )
    return traj[0] if single else traj


def _resolve_engine(engine: str, controller, with_sensor: bool = False) -> str:
    """The fixed-step engine to run: "auto" picks C when it implements the controller (and
    the loop has no sensor model, which only the numpy engine implements)."""
    from . import cengine

    if engine == "auto":
        usable = cengine.available() and cengine.supports(controller) and not with_sensor
        return "c" if usable else "numpy"
    if engine == "c" and with_sensor:
        raise ValueError("engine='c' has no sensor model (noise, delay); use engine='numpy'")
    if engine == "c" and not cengine.supports(controller):
        raise ValueError(
            f"engine='c' implements LFBController and LQRController only; got "
            f"{type(controller).__name__} (use engine='numpy' or 'auto')"
        )
    return engine


def _terminal_status(state, fall_angle):
    """Status code after a step for each member (COMPLETED means 'still running')."""
    status = np.full(state.shape[0], SimStatus.COMPLETED, dtype=np.int8)
    status[np.abs(state[:, THETA]) >= fall_angle] = SimStatus.FELL
    status[~np.all(np.isfinite(state), axis=1)] = SimStatus.NONFINITE
    return status


def _rk4_batch(
    x0,
    dt,
    n_steps,
    record_every,
    *,
    params,
    controller,
    speed_ref,
    torque_limit,
    hold_steps,
    fall_angle,
    feedback=None,
):
    n = x0.shape[0]
    n_rec = n_steps // record_every + 1
    t = np.arange(n_rec) * (dt * record_every)
    states = np.full((n, n_rec, STATE_SIZE), np.nan)
    torques = np.full((n, n_rec), np.nan)
    saturated = np.zeros((n, n_rec), dtype=bool)
    status = np.full(n, SimStatus.COMPLETED, dtype=np.int8)
    end_step = np.full(n, n_steps)
    alive = np.ones(n, dtype=bool)
    x = x0.copy()

    def control(state):
        out = controller(state, speed_ref)
        torque, sat = _saturate(out.torque, torque_limit)
        return torque, sat, out.status

    def f(state, torque):
        return dynamics(params, state, torque)

    held = None
    if feedback is not None:
        idle = (np.zeros(n), np.zeros(n, dtype=bool), np.zeros(n, dtype=np.int8))
        delay_line = DelayLine(feedback["delay"], idle)
    with np.errstate(invalid="ignore", over="ignore", divide="ignore"):
        start = _terminal_status(x, fall_angle)
        for k in range(n_steps + 1):
            if k == 0:
                status[start != 0] = start[start != 0]
                end_step[start != 0] = 0
                alive &= start == 0
            if hold_steps is None:
                held = control(x)
            elif k % hold_steps == 0:
                if feedback is None:
                    held = control(x)
                else:  # the law sees a noisy sample; its torque arrives `delay` periods later
                    held = delay_line.push(control(x + feedback["noise"][:, k // hold_steps]))
            torque, sat, ctrl_status = held
            singular = alive & (ctrl_status != ControlStatus.OK)
            if np.any(singular):
                code = np.where(
                    ctrl_status == ControlStatus.NONFINITE, SimStatus.NONFINITE, SimStatus.SINGULAR
                )
                status[singular] = code[singular]
                end_step[singular] = k
                alive &= ~singular
            if k % record_every == 0:
                j = k // record_every
                states[alive, j] = x[alive]
                torques[alive, j] = torque[alive]
                saturated[alive, j] = sat[alive]
                # the state at which a member ended is its last sample
                ended_now = end_step == k
                states[ended_now, j] = x[ended_now]
            if k == n_steps or not np.any(alive):
                break
            if hold_steps is None:
                k1 = f(x, torque)
                t2, _, s2 = control(x + 0.5 * dt * k1)
                k2 = f(x + 0.5 * dt * k1, t2)
                t3, _, s3 = control(x + 0.5 * dt * k2)
                k3 = f(x + 0.5 * dt * k2, t3)
                t4, _, s4 = control(x + dt * k3)
                k4 = f(x + dt * k3, t4)
                stage_bad = alive & ((s2 != 0) | (s3 != 0) | (s4 != 0))
                if np.any(stage_bad):
                    status[stage_bad] = SimStatus.SINGULAR
                    end_step[stage_bad] = k
                    alive &= ~stage_bad
            else:
                k1 = f(x, torque)
                k2 = f(x + 0.5 * dt * k1, torque)
                k3 = f(x + 0.5 * dt * k2, torque)
                k4 = f(x + dt * k3, torque)
            x_new = x + (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
            x = np.where(alive[:, None], x_new, x)
            after = _terminal_status(x, fall_angle)
            ended = alive & (after != 0)
            if np.any(ended):
                status[ended] = after[ended]
                end_step[ended] = k + 1
                alive &= ~ended
                j_end = (k + 1) // record_every
                if (k + 1) % record_every == 0:
                    states[ended, j_end] = x[ended]
    end_time = end_step * dt
    return t, states, torques, saturated, status, end_time


def _reference_batch(
    x0,
    dt,
    n_steps,
    record_every,
    *,
    params,
    controller,
    speed_ref,
    torque_limit,
    hold_steps,
    fall_angle,
    rtol,
    atol,
    feedback=None,
):
    from scipy.integrate import solve_ivp  # only the reference needs scipy

    n_rec = n_steps // record_every + 1
    t_rec = np.arange(n_rec) * (dt * record_every)
    t_final = n_steps * dt
    n = x0.shape[0]
    states = np.full((n, n_rec, STATE_SIZE), np.nan)
    torques = np.full((n, n_rec), np.nan)
    saturated = np.zeros((n, n_rec), dtype=bool)
    status = np.full(n, SimStatus.COMPLETED, dtype=np.int8)
    end_time = np.full(n, t_final)

    def law(state):
        out = controller(state[None, :], speed_ref)
        torque, sat = _saturate(out.torque, torque_limit)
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
    for i in range(n):
        y = x0[i].copy()
        code = int(_terminal_status(y[None, :], fall_angle)[0])
        t0 = 0.0
        ts, ys, held_torque, held_sat = [], [], [], []
        if feedback is not None:
            delay_line = DelayLine(feedback["delay"], (0.0, False, int(ControlStatus.OK)))
        for seg in range(n_segments):
            if code != SimStatus.COMPLETED:
                break
            t1 = t_final if seg == n_segments - 1 else (seg + 1) * segment
            if hold_steps is None:

                def rhs(_t, s):
                    return dynamics(params, s, law(s)[0])
            else:
                if feedback is None:
                    held, sat, ctrl = law(y)
                else:
                    held, sat, ctrl = delay_line.push(law(y + feedback["noise"][i, seg]))
                if ctrl != ControlStatus.OK:
                    code = (
                        SimStatus.SINGULAR
                        if ctrl == ControlStatus.SINGULAR
                        else SimStatus.NONFINITE
                    )
                    end_time[i] = t0
                    break

                def rhs(_t, s, held=held):
                    return dynamics(params, s, held)

            mask = (t_rec >= t0 - 1e-12) & (t_rec <= t1 + 1e-12)
            if ts:
                mask &= t_rec > ts[-1][-1] + 1e-12
            sol = solve_ivp(
                rhs,
                (t0, t1),
                y,
                method="DOP853",
                t_eval=t_rec[mask],
                rtol=rtol,
                atol=atol,
                events=events,
            )
            if sol.t.size:
                ts.append(sol.t)
                ys.append(sol.y.T)
                if hold_steps is not None:
                    held_torque.append(np.full(sol.t.size, held))
                    held_sat.append(np.full(sol.t.size, sat))
            if sol.status == 1:  # a terminal event
                fired = [k for k, te in enumerate(sol.t_events) if te.size]
                code = SimStatus.FELL if fired[0] == 0 else SimStatus.SINGULAR
                end_time[i] = float(sol.t_events[fired[0]][0])
                break
            if sol.status < 0 or not np.all(np.isfinite(sol.y[:, -1])):
                code = SimStatus.NONFINITE
                end_time[i] = float(sol.t[-1])
                break
            y = sol.y[:, -1].copy()
            t0 = t1
        status[i] = code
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
    return t_rec, states, torques, saturated, status, end_time
