"""Closed-loop simulation of a plant (by default eqs. 1-2) under a controller.

One keyword-only :func:`simulate` composes plant, controller, torque saturation, sampling and
logging for a batch of initial states. It validates the call into a :class:`~twr.loop.LoopSpec`,
hands it to one engine of :mod:`twr.engines` and wraps the result as a
:class:`~twr.trajectory.Trajectory`. Two integrators of known relation:

- ``method="rk4"``: classical fixed-step Runge-Kutta, vectorised over the batch (engine
  ``"numpy"``, the readable reference, or ``"c"``, libtwr in the same operation order);
- ``method="reference"``: scipy's adaptive DOP853 per member at tight tolerances.

A member ends with a status: COMPLETED (reached t_final), FELL (|theta| reached the fall
angle), SINGULAR (the controller reported its singularity), NONFINITE (NaN or inf). One
member ending never stops the others; samples after a member's end are NaN.
"""

from __future__ import annotations

import math
import os
from dataclasses import asdict

import numpy as np

from .controllers.base import Controller
from .engines import libtwr, numpy_rk4, scipy_reference
from .estimators import Estimator
from .instruments import Instruments
from .loop import STATUS_MESSAGES, LoopSpec, SimStatus
from .model import STATE_SIZE, THETA
from .motor import MotorModel
from .params import RobotParams
from .sensing import SensorModel
from .trajectory import Trajectory, load_npz

__all__ = [
    "SimStatus",
    "Trajectory",
    "simulate",
    "STATUS_MESSAGES",
    "load_npz",
    "METHODS",
    "ENGINES",
    "resolve_engine",
    "memory_estimate",
    "memory_limit",
    "BYTES_PER_SAMPLE",
    "BYTES_PER_MEMBER",
]

#: Memory one recorded sample of one member takes while a run is recorded and wrapped: state
#: (4 doubles), torque, limit flag, Lyapunov value, and the temporaries of computing the
#: Lyapunov values of the whole record (measured: tests/test_simulate_memory.py).
BYTES_PER_SAMPLE = 160
#: Memory each member takes besides its samples: its start, status, end time, message and
#: step-metric accumulators and the per-member arrays of the result (measured 1340 bytes on
#: the C engine and 620 on numpy's for 2-sample runs of 2000 to 100000 members:
#: tests/test_simulate_memory.py). A short wide batch is made of this term.
BYTES_PER_MEMBER = 1450

METHODS = ("rk4", "reference")
ENGINES = ("auto", "numpy", "c")


def simulate(
    *,
    params: RobotParams,
    controller: Controller,
    initial_state,
    t_final: float,
    dt: float = 1e-3,
    plant: str = "paper",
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
    motor: MotorModel | None = None,
    instruments: Instruments | None = None,
    estimator: Estimator | None = None,
) -> Trajectory:
    """Simulate the closed loop from one or many initial states.

    Parameters
    ----------
    params : RobotParams
        The plant's parameters (it may differ from the robot the controller was designed for).
    controller : Controller
        Any controller of :mod:`twr.controllers`.
    initial_state : array (4,) or (N, 4)
        Physical initial state(s) (x m, xdot m/s, theta rad, thetadot rad/s).
    t_final : float
        Horizon, s.
    dt : float
        RK4 step, and the sampling interval of the output (times ``record_every``), s.
    plant : str
        Plant model, a key of :data:`twr.plants.PLANTS` (default: the paper's eqs. 1-2).
    speed_ref : float
        Desired forward speed, m/s.
    torque_limit : float, optional
        Symmetric wheel-torque limit |T| <= torque_limit, N m; None for unlimited.
    control_period : float, optional
        Period of a sampled controller with zero-order hold, s, a multiple of ``dt``; None
        evaluates the law continuously (at every RK4 stage).
    sensor : SensorModel, optional
        Measurement noise and transport delay of the sampled controller
        (:mod:`twr.sensing`); needs ``control_period``.
    method : {"rk4", "reference"}
        Fixed-step RK4, or scipy DOP853 with ``rtol``/``atol`` (output on the same grid).
    engine : {"auto", "numpy", "c"}
        Implementation of the fixed-step method: ``"c"`` is libtwr (the fast path; its
        plants, laws and estimators only), ``"numpy"`` the readable reference,
        ``"auto"`` (default) C when it supports the loop and numpy otherwise. Both give the
        same trajectories (same operation order, to about 1e-12).
    threads : int
        Threads of the C engine (results do not depend on it).
    record_every : int
        Keep every ``record_every``-th step in the output.
    fall_angle : float
        |theta| at which the robot has fallen, rad (default 90 degrees).
    rtol, atol : float
        Tolerances of ``method="reference"``.
    motor : MotorModel, optional
        DC motors and driver between the law's torque request and the wheels
        (:mod:`twr.motor`); runs with ``method="rk4"`` (either engine).
    instruments : Instruments, optional
        Gyro, accelerometer and encoders read at each control instant (:mod:`twr.instruments`);
        needs ``control_period`` and an ``estimator``. Runs with ``method="rk4"``.
    estimator : Estimator, optional
        Complementary or Kalman filter from the readings to the state the controller sees
        (:mod:`twr.estimators`).

    Returns
    -------
    Trajectory
    """
    if method not in METHODS:
        raise ValueError(f"method must be one of {METHODS}; got {method!r}")
    if engine not in ENGINES:
        raise ValueError(f"engine must be one of {ENGINES}; got {engine!r}")
    if method == "reference" and engine != "auto":  # it would be ignored: DOP853 is scipy's
        raise ValueError(
            f"engine picks the fixed-step RK4 (method='rk4'); method='reference' is scipy's "
            f"DOP853: give one of them, not engine={engine!r} with method='reference'"
        )
    spec = LoopSpec(
        params=params,
        controller=controller,
        t_final=t_final,
        dt=dt,
        plant=plant,
        speed_ref=speed_ref,
        torque_limit=torque_limit,
        control_period=control_period,
        sensor=sensor,
        record_every=record_every,
        fall_angle=fall_angle,
        rtol=rtol,
        atol=atol,
        threads=threads,
        motor=motor,
        instruments=instruments,
        estimator=estimator,
    )
    x0 = np.asarray(initial_state, dtype=float)
    single = x0.ndim == 1
    x0 = np.atleast_2d(x0)
    if x0.ndim != 2 or x0.shape[1] != STATE_SIZE:
        raise ValueError(
            f"initial_state must have shape (4,) or (N, 4); got {np.shape(initial_state)}"
        )
    _check_memory(x0.shape[0], spec)
    if method == "rk4":
        engine = resolve_engine(engine, spec)
        result = (libtwr.run if engine == "c" else numpy_rk4.run)(x0, spec)
    elif motor is not None or estimator is not None:
        raise ValueError("motor and estimator run with method='rk4' only (engine numpy or c)")
    else:
        engine = "scipy"
        result = scipy_reference.run(x0, spec)
    traj = _trajectory(result, spec, method, engine)
    return traj[0] if single else traj


def memory_estimate(n_members: int, spec: LoopSpec) -> int:
    """Bytes a run of ``n_members`` initial states under ``spec`` needs: its record and
    each member's own arrays."""
    return int(n_members) * (spec.n_records * BYTES_PER_SAMPLE + BYTES_PER_MEMBER)


def memory_limit() -> int:
    """The most memory one run may ask for: half of this machine's physical memory (4 GiB
    where that cannot be read)."""
    try:
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES") // 2
    except (AttributeError, ValueError, OSError):
        return 4 << 30


def _check_memory(n_members: int, spec: LoopSpec) -> None:
    need, limit = memory_estimate(n_members, spec), memory_limit()
    if need > limit:
        every = math.ceil(need / limit) * spec.record_every
        raise ValueError(
            f"record_every = {spec.record_every} keeps {spec.n_records:.3g} samples x "
            f"{n_members} run(s), about {_size(need)}, more than the {_size(limit)} allowed "
            f"(half of this machine's memory): give record_every >= {every} or a shorter "
            "t_final"
            if n_members * BYTES_PER_MEMBER <= limit // 2
            else f"initial_state holds {n_members} runs, about {_size(need)}, more than the "
            f"{_size(limit)} allowed (half of this machine's memory): run fewer at a time"
        )


def _size(n: int) -> str:
    for unit, scale in (("TB", 1e12), ("GB", 1e9), ("MB", 1e6)):
        if n >= scale:
            return f"{n / scale:.3g} {unit}"
    return f"{n / 1e3:.3g} kB"


def resolve_engine(engine: str, spec: LoopSpec) -> str:
    """The fixed-step engine that runs ``spec``: "auto" picks C when it is built and
    implements the loop (plant, controller, estimator), numpy otherwise.

    Raises
    ------
    ValueError
        For ``engine="c"`` and a loop the C engine does not implement.
    """
    one_robot = isinstance(spec.params, RobotParams)  # libtwr runs one plant per call
    if engine == "auto":
        usable = one_robot and libtwr.usable(*_c_loop(spec))
        return "c" if usable else "numpy"
    if engine == "c":
        reason = libtwr.unsupported(*_c_loop(spec))
        if not reason and not one_robot:
            reason = "engine='c' runs one robot (RobotParams), not a batch of plants; use 'numpy'"
        if reason:
            raise ValueError(reason)
    return engine


def _c_loop(spec: LoopSpec) -> tuple:
    """What the C engine needs to know to say whether it implements ``spec``."""
    return spec.controller, spec.plant, spec.sensor, spec.motor, spec.estimator


def _trajectory(result, spec: LoopSpec, method: str, engine: str) -> Trajectory:
    t, states, torques, saturated, status, end_time, step_metrics = result
    with np.errstate(invalid="ignore", over="ignore"):
        lyap = np.asarray(spec.controller.lyapunov(states, spec.speed_ref), dtype=float)
    lyap = np.where(np.isnan(states[..., THETA]), np.nan, lyap)
    messages = [
        f"{STATUS_MESSAGES[SimStatus(s)]} (t = {e:.4g} s)"
        for s, e in zip(status, end_time, strict=True)
    ]
    meta = dict(
        controller=getattr(spec.controller, "name", type(spec.controller).__name__),
        method=method,
        engine=engine,
        plant=spec.plant,
        dt=spec.dt,
        t_final=spec.t_final,
        speed_ref=spec.speed_ref,
        torque_limit=spec.torque_limit,
        control_period=spec.control_period,
        sensor=None if spec.sensor is None else asdict(spec.sensor),
        motor=None if spec.motor is None else spec.motor.to_dict(),
        instruments=None if spec.instruments is None else asdict(spec.instruments),
        estimator=None if spec.estimator is None else _described(spec.estimator),
        fall_angle=spec.fall_angle,
        params=spec.params.to_dict(),
    )
    return Trajectory(
        t=t,
        state=states,
        torque=torques,
        lyapunov=lyap,
        saturated=saturated,
        status=status,
        message=messages,
        end_time=end_time,
        meta=meta,
        step_metrics=step_metrics,
    )


def _described(estimator) -> dict:
    """The kind and settings of an estimator, for the trajectory's metadata."""
    return {"kind": type(estimator).__name__, **asdict(estimator)}
