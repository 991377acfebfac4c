"""Closed-loop simulation of a plant (by default eqs. 1-2) under a controller.

One keyword-only :func:`simulate` composes plant, controller, torque saturation, sampling and
logging for a batch of initial states. It validates the call into a :class:`~twr.sim.loop.LoopSpec`,
hands it to one engine of :mod:`twr.sim.engines` and wraps the result as a
:class:`~twr.sim.trajectory.Trajectory`. Two integrators of known relation:

- ``method="rk4"``: classical fixed-step Runge-Kutta, vectorised over the batch (engine
  ``"numpy"``, the readable reference, or ``"c"``, libtwr in the same operation order);
- ``method="reference"``: scipy's adaptive DOP853 per member at tight tolerances.

A member ends with a status: COMPLETED (reached t_final), FELL (|theta| reached the fall
angle), SINGULAR (the controller reported its singularity), NONFINITE (NaN or inf). One
member ending never stops the others; samples after a member's end are NaN.
"""

from __future__ import annotations

import inspect
import math
import os
from dataclasses import asdict

import numpy as np

from twr.params import RobotParams, real_array, whole_number
from twr.plants.model import STATE_SIZE, THETA
from twr.sim.engines import libtwr, numpy_rk4, scipy_reference
from twr.sim.loop import STATUS_MESSAGES, EngineResult, LoopSpec, SimStatus
from twr.sim.numerics import rk4_unstable_modes
from twr.sim.stepmetrics import FIELDS as STEP_FIELDS
from twr.sim.trajectory import Trajectory, load_npz

__all__ = [
    "SimStatus",
    "Trajectory",
    "simulate",
    "simulate_spec",
    "as_batch",
    "simulate_substepped",
    "MAX_SUBSTEPS",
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
#: step-metric accumulators and the per-member arrays of the result (measured 1570 bytes on
#: the C engine, whose kernel returns its 19 metrics and carries 41 accumulator slots per
#: member from chunk to chunk, and 620 on numpy's for 2-sample runs of 2000 to 100000
#: members: tests/test_simulate_memory.py). A short wide batch is made of this term.
BYTES_PER_MEMBER = 1700

METHODS = ("rk4", "reference")
ENGINES = ("auto", "numpy", "c")


def simulate(*, initial_state, method: str = "rk4", engine: str = "auto", **loop) -> Trajectory:
    """Simulate the closed loop from one or many initial states.

    Parameters
    ----------
    initial_state : array (4,) or (N, 4)
        Physical initial state(s) (x m, xdot m/s, theta rad, thetadot rad/s).
    method : {"rk4", "reference"}
        Fixed-step RK4, or scipy DOP853 with ``rtol``/``atol`` (output on the same grid).
    engine : {"auto", "numpy", "c"}
        Implementation of the fixed-step method: ``"c"`` is libtwr (the fast path; its
        plants, laws and estimators only), ``"numpy"`` the readable reference,
        ``"auto"`` (default) C when it supports the loop and numpy otherwise. Both give the
        same trajectories (same operation order, to about 1e-12).
    **loop
        The loop, the keywords of :class:`~twr.sim.loop.LoopSpec` (documented there, validated
        by it): ``params``, ``controller`` and ``t_final``, and optionally ``dt``, ``plant``,
        ``speed_ref``, ``torque_limit``, ``control_period``, ``sensor``, ``record_every``,
        ``fall_angle``, ``rtol``, ``atol``, ``threads``, ``motor``, ``instruments``,
        ``estimator``, ``slope`` and ``push``. The motor and the estimator run with
        ``method="rk4"`` only.

    Returns
    -------
    Trajectory
    """
    _check_choices(method, engine)  # before the loop's own validation
    return simulate_spec(LoopSpec(**loop), initial_state, method=method, engine=engine)


def _signature() -> inspect.Signature:
    """simulate's keywords as help() shows them: its own and every field of LoopSpec."""
    fields = [
        p.replace(kind=inspect.Parameter.KEYWORD_ONLY)
        for p in inspect.signature(LoopSpec).parameters.values()
    ]
    own = inspect.signature(simulate).parameters
    head = [own["initial_state"], *fields[:3]]
    tail = [*fields[3:], own["method"], own["engine"]]
    return inspect.Signature([*head, *tail], return_annotation=Trajectory)


simulate.__signature__ = _signature()


def _check_choices(method: str, engine: str) -> None:
    if method not in METHODS:
        raise ValueError(f"method must be one of {METHODS}; got {method!r}")
    if engine not in ENGINES:
        raise ValueError(f"engine must be one of {ENGINES}; got {engine!r}")
    if method == "reference" and engine != "auto":  # it would be ignored: DOP853 is scipy's
        raise ValueError(
            f"engine picks the fixed-step RK4 (method='rk4'); method='reference' is scipy's "
            f"DOP853: give one of them, not engine={engine!r} with method='reference'"
        )


def simulate_spec(
    spec: LoopSpec, initial_state, *, method: str = "rk4", engine: str = "auto"
) -> Trajectory:
    """:func:`simulate` of a :class:`~twr.sim.loop.LoopSpec` built already: the spec goes to the
    engine whole. Returns a :class:`~twr.sim.trajectory.Trajectory` (a batch for (N, 4)
    ``initial_state``)."""
    _check_choices(method, engine)
    x0, single = as_batch(initial_state, STATE_SIZE)
    check = None
    if method == "rk4":
        engine = resolve_engine(engine, spec)
    _check_memory(x0.shape[0], spec, engine if method == "rk4" else "scipy")
    if method == "rk4":
        # a member whose linearised loop RK4 cannot integrate at dt is not run: it would
        # diverge numerically and end as a fall the robot does not make
        check = rk4_unstable_modes(spec, x0.shape[0])
        unstable = check.unstable
        result = None
        if not unstable.all():
            result = (libtwr.run if engine == "c" else numpy_rk4.run)(x0, spec)
        if unstable.any():
            result = _refuse_unstable(x0, spec, unstable, result)
    elif spec.motor is not None or spec.estimator is not None:
        raise ValueError("motor and estimator run with method='rk4' only (engine numpy or c)")
    else:
        engine = "scipy"
        result = scipy_reference.run(x0, spec)
    traj = _trajectory(result, spec, method, engine, check)
    return traj[0] if single else traj


def as_batch(initial_state, size: int) -> tuple[np.ndarray, bool]:
    """(states (N, size), whether one state was given) of ``initial_state`` (size,) or
    (N, size); a ``ValueError`` naming it for any other shape."""
    x0 = real_array(initial_state, "initial_state", finite=False)
    single = x0.ndim == 1
    x0 = np.atleast_2d(x0)
    if x0.ndim != 2 or x0.shape[1] != size:
        raise ValueError(
            f"initial_state must have shape ({size},) or (N, {size}); got {np.shape(initial_state)}"
        )
    return x0, single


def _refuse_unstable(x0: np.ndarray, spec: LoopSpec, unstable: np.ndarray, result=None):
    """The :class:`EngineResult` with the ``unstable`` members (N,) bool not integrated: status
    NUMERICAL at t = 0, their initial state as their one sample, no metrics (NaN). ``result``
    is the engine's run of all members (None when none was integrated)."""
    n = x0.shape[0]
    if result is None:
        k = spec.n_records
        states = np.full((n, k, STATE_SIZE), np.nan)
        metrics = {key: np.full(n, np.nan) for key in STEP_FIELDS}
        result = EngineResult(
            spec.record_times,
            states,
            np.full((n, k), np.nan),
            np.zeros((n, k), dtype=bool),
            np.zeros(n, dtype=np.int8),
            np.zeros(n),
            metrics,
        )
    t, states, torques, saturated, status, end_time, metrics = result
    states, torques = states.copy(), torques.copy()
    states[unstable] = np.nan
    states[unstable, 0] = x0[unstable]
    torques[unstable] = np.nan
    saturated = np.where(unstable[:, None], False, saturated)
    status = np.where(unstable, np.int8(SimStatus.NUMERICAL), status).astype(np.int8)
    end_time = np.where(unstable, 0.0, end_time)
    if metrics is not None:
        metrics = {key: np.where(unstable, np.nan, v) for key, v in metrics.items()}
    return EngineResult(t, states, torques, saturated, status, end_time, metrics)


#: Most RK4 steps per step of the caller's grid that :func:`simulate_substepped` tries.
MAX_SUBSTEPS = 1024


def simulate_substepped(**kwargs) -> Trajectory:
    """:func:`simulate` with the keywords given, and, while a member ends NUMERICAL (RK4
    cannot integrate its loop at the step), again with each step cut in 2, 4, 8, ... up to
    :data:`MAX_SUBSTEPS` RK4 steps; the record keeps the caller's grid (``record_every``
    times the substeps). For searches over gains, whose stiff members would otherwise count
    as falls. ``traj.meta["substeps"]`` is the number used (1: none); a member still
    NUMERICAL at the cap stays so."""
    dt = kwargs.get("dt", 1e-3)
    every = kwargs.get("record_every", 1)
    n = 1
    while True:
        traj = simulate(**{**kwargs, "dt": dt / n, "record_every": every * n})
        numerical = np.any(np.asarray(traj.status) == SimStatus.NUMERICAL)
        if not numerical or n >= MAX_SUBSTEPS or kwargs.get("method", "rk4") != "rk4":
            traj.meta["substeps"] = n
            return traj
        n *= 2


def memory_estimate(n_members: int, spec: LoopSpec, engine: str = "c") -> int:
    """Bytes a run of ``n_members`` initial states under ``spec`` needs on ``engine``: its
    record and each member's own arrays (every engine accumulates its every-step metrics as
    it goes: no engine keeps more than the record)."""
    n_members = whole_number(n_members, "n_members", low=1)
    n = int(n_members)
    return n * (spec.n_records * BYTES_PER_SAMPLE + BYTES_PER_MEMBER)


def memory_limit() -> int:
    """The most memory one run may ask for: half of this machine's physical memory (4 GiB
    where that cannot be read)."""
    try:
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES") // 2
    except (AttributeError, ValueError, OSError):
        return 4 << 30


def _check_memory(n_members: int, spec: LoopSpec, engine: str) -> None:
    need, limit = memory_estimate(n_members, spec, engine), memory_limit()
    if need <= limit:
        return
    n = int(n_members)
    # what record_every does not change: the members' own arrays
    fixed = need - n * spec.n_records * BYTES_PER_SAMPLE
    samples = (limit - fixed) // (n * BYTES_PER_SAMPLE)  # samples per member that fit
    if samples >= 2:
        every = max(spec.record_every + 1, math.ceil(spec.n_steps / (samples - 1)))
        raise ValueError(
            f"record_every = {spec.record_every} keeps {spec.n_records:.3g} samples x "
            f"{n_members} run(s), about {_size(need)}, more than the {_size(limit)} allowed "
            f"(half of this machine's memory): give record_every >= {every} or a shorter "
            "t_final"
        )
    raise ValueError(
        f"initial_state holds {n_members} runs, about {_size(need)}, more than the "
        f"{_size(limit)} allowed (half of this machine's memory): run fewer at a time or "
        "give a shorter t_final"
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
        usable = one_robot and libtwr.usable(spec.controller, spec.plant, spec.estimator)
        return "c" if usable and spec.push is None else "numpy"
    if engine == "c":
        reason = libtwr.unsupported(spec.controller, spec.plant, spec.estimator)
        if not reason and not one_robot:
            reason = "engine='c' runs one robot (RobotParams), not a batch of plants; use 'numpy'"
        if not reason and spec.push is not None:
            reason = "engine='c' runs no push; use 'numpy' or 'auto'"
        if reason:
            raise ValueError(reason)
    return engine


def _trajectory(result, spec: LoopSpec, method: str, engine: str, check=None) -> Trajectory:
    t, states, torques, saturated, status, end_time, step_metrics = result
    with np.errstate(invalid="ignore", over="ignore"):
        lyap = np.asarray(spec.controller.lyapunov(states, spec.speed_ref), dtype=float)
    lyap = np.where(np.isnan(states[..., THETA]), np.nan, lyap)
    messages = [
        f"{STATUS_MESSAGES[SimStatus(s)]} (t = {e:.4g} s)"
        for s, e in zip(status, end_time, strict=True)
    ]
    if check is not None:  # say why a member was not integrated
        for i in np.flatnonzero(check.unstable):
            messages[i] = check.message(i)
    meta = dict(
        controller=getattr(spec.controller, "name", type(spec.controller).__name__),
        method=method,
        engine=engine,
        plant=spec.plant.name,
        dt=spec.dt,
        record_every=spec.record_every,
        t_final=spec.t_final,
        speed_ref=spec.speed_ref,
        torque_limit=spec.torque_limit,
        control_period=spec.control_period,
        sensor=None if spec.sensor is None else asdict(spec.sensor),
        motor=None if spec.motor is None else spec.motor.to_dict(),
        instruments=None if spec.instruments is None else asdict(spec.instruments),
        estimator=None if spec.estimator is None else _described(spec.estimator),
        fall_angle=spec.fall_angle,
        slope=spec.slope,
        push=None if spec.push is None else asdict(spec.push),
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
