"""The C engine: libtwr (``csrc/``) through its cffi binding ``twr._libtwr``.

Python validates and allocates, C loops: :func:`rk4_batch` has the signature and the
result of the numpy reference (:mod:`twr.sim.engines.numpy_rk4`) and the same semantics and
operation order, so the two give the same trajectories to ``C_VS_PYTHON``. The thin
wrappers of the control laws, the dynamics and the RK4 step evaluate the C functions at
many states (a Python loop: they are for tests and export checks, not for speed).
"""

from __future__ import annotations

import math

import numpy as np

from twr.controllers.lfb import LFBController
from twr.controllers.lfb_reaction import LFBReactionController
from twr.controllers.lqr import LQRController
from twr.params import RobotParams, real_array
from twr.plants import get_plant
from twr.sim.c.checks import MAX_STEP_S, c_scalar, c_states
from twr.sim.chunking import run_in_chunks
from twr.sim.stepmetrics import FIELDS

try:  # the extension is built by ``pip install``; a source tree without it still imports
    from twr._libtwr import ffi, lib
except ImportError as exc:  # pragma: no cover - exercised only without a build
    ffi = lib = None
    _IMPORT_ERROR = str(exc)
else:
    _IMPORT_ERROR = ""

__all__ = [
    "available",
    "supports",
    "precision_bits",
    "c_params",
    "c_controller",
    "c_lfb_reaction",
    "rk4_batch",
    "rollout_final",
    "control",
    "lfb_v",
    "lfb_v1",
    "lfb_in_region",
    "dynamics",
    "rk4_step",
    "c_states",
    "c_scalar",
    "step_metrics",
]

_VARIANTS = {"corrected": 0, "printed": 1}
#: Batch kernels of libtwr (``twr_kernel``): "exact" is bit for bit a loop of single calls
#: (C_VS_PYTHON of the numpy reference), "fast" rearranges the arithmetic (FAST_KERNEL).
KERNELS = {"exact": 0, "fast": 1}
#: The control laws libtwr implements (exactly these classes: a subclass may override the law).
CONTROLLERS = (LFBController, LQRController, LFBReactionController)


def available() -> bool:
    """Whether the compiled extension could be imported."""
    return lib is not None


def _lib():
    if lib is None:
        raise RuntimeError(
            f"the C engine is not built ({_IMPORT_ERROR}); reinstall the package with "
            "`pip install -e .` (it needs a C compiler)"
        )
    return lib


def supports(controller) -> bool:
    """Whether the C engine implements this controller (exactly one of
    :data:`CONTROLLERS`; subclasses may override the law and stay on the numpy engine)."""
    return type(controller) in CONTROLLERS


def precision_bits() -> int:
    """Bits of ``twr_real`` in the built extension (64: double)."""
    return int(_lib().twr_precision_bits())


def _check(code: int, what: str) -> None:
    if code != 0:
        message = ffi.string(_lib().twr_error_message(code)).decode()
        raise ValueError(f"{what}: {message} (libtwr error {code})")


def c_params(params: RobotParams):
    """A filled ``twr_params *`` for the robot."""
    p = ffi.new("twr_params *")
    _check(
        _lib().twr_params_init(
            p, params.M, params.m, params.I, params.Ip, params.l, params.r, params.g
        ),
        "robot parameters",
    )
    return p


def c_lfb_reaction(controller: LFBReactionController):
    """A filled ``twr_lfb_reaction *`` for the reaction plant's LFB law."""
    g = controller.gains
    gains = ffi.new("twr_lfb_gains *", {"k1": g.k1, "kd": g.kd, "kv": g.kv, "kw": g.kw})
    out = ffi.new("twr_lfb_reaction *")
    _check(
        _lib().twr_lfb_reaction_init(
            out, c_params(controller.params), gains, controller.singular_guard
        ),
        "reaction LFB controller",
    )
    return out


def c_controller(controller):
    """A filled ``twr_controller *`` for one of :data:`CONTROLLERS`.

    Raises
    ------
    ValueError
        For any other controller (the C engine implements only these laws).
    """
    L = _lib()
    out = ffi.new("twr_controller *")
    if type(controller) is LFBController:
        g = controller.gains
        gains = ffi.new("twr_lfb_gains *", {"k1": g.k1, "kd": g.kd, "kv": g.kv, "kw": g.kw})
        lfb = ffi.new("twr_lfb *")
        _check(
            L.twr_lfb_init(
                lfb,
                c_params(controller.params),
                gains,
                _VARIANTS[controller.variant],
                controller.singular_guard,
            ),
            "LFB controller",
        )
        _check(L.twr_controller_lfb(out, lfb), "LFB controller")
    elif type(controller) is LFBReactionController:
        _check(L.twr_controller_lfb_reaction(out, c_lfb_reaction(controller)), "reaction LFB")
    elif type(controller) is LQRController:
        lqr = ffi.new("twr_lqr *")
        K = ffi.new("twr_real[4]", [float(k) for k in controller.K])
        _check(L.twr_lqr_init(lqr, K, int(controller.include_position)), "LQR controller")
        _check(L.twr_controller_lqr(out, lqr), "LQR controller")
        if controller.P is not None:  # its V = z' P z, observed by the rollouts' metrics
            n = 4 if controller.include_position else 3
            P = np.ascontiguousarray(controller.P, dtype=float)
            if P.shape != (n, n):
                raise ValueError(f"the LQR's cost matrix P must be {n} x {n}; got {P.shape}")
            cost = ffi.new("twr_real[]", P.reshape(-1).tolist())
            _check(L.twr_controller_lqr_cost(out, cost), "LQR cost matrix")
    else:
        names = ", ".join(c.__name__ for c in CONTROLLERS)
        raise ValueError(
            f"the C engine implements {names} only; got {type(controller).__name__} "
            "(use engine='numpy')"
        )
    return out


#: Longest RK4 step the binding takes, s (a step of hours is no integration of this robot;
#: the bound keeps the record's times finite).
MAX_DT = 1.0


def _config(
    dt, n_steps, speed_ref, torque_limit, hold_steps, record_every, fall_angle, plant="paper"
):
    code = get_plant(plant).c_code("the C engine")
    cfg = ffi.new("twr_rollout_config *")
    cfg.plant = code
    cfg.dt = c_scalar(dt, "dt", "s", positive=True)
    if cfg.dt > MAX_DT:
        raise ValueError(f"dt must be at most {MAX_DT:g} s; got {dt!r}")
    cfg.n_steps = _count(n_steps, "n_steps", 1)
    cfg.speed_ref = c_scalar(speed_ref, "speed_ref", "m/s")
    cfg.torque_limit = (
        0.0
        if torque_limit is None
        else c_scalar(torque_limit, "torque_limit", "N m", positive=True)
    )
    cfg.hold_steps = 0 if hold_steps is None else _count(hold_steps, "hold_steps", 1)
    cfg.record_every = _count(record_every, "record_every", 1)
    cfg.fall_angle = c_scalar(fall_angle, "fall_angle", "rad", positive=True)
    return cfg


def _chunk_config(cfg, n_steps: int, record_every: int):
    """A copy of the validated config ``cfg`` for one chunk of ``n_steps`` steps, recorded
    every ``record_every`` (the rest, the plant's code included, is checked once)."""
    chunk = ffi.new("twr_rollout_config *", cfg[0])
    chunk.n_steps = _count(n_steps, "n_steps", 0)
    chunk.record_every = _count(record_every, "record_every", 1)
    return chunk


def _count(value, name: str, low: int) -> int:
    if isinstance(value, bool | np.bool_) or not isinstance(value, int | np.integer):
        raise ValueError(f"{name} must be an integer >= {low}; got {value!r}")
    if not low <= value <= 2**62:
        raise ValueError(f"{name} must be an integer in [{low}, 2^62]; got {value}")
    return int(value)


def check_reference(controller, speed_ref: float) -> None:
    """Raise ``ValueError`` for a speed reference the C law cannot follow (a position-feedback
    LQR regulates x to 0: its reference must be 0)."""
    if type(controller) is LQRController and controller.include_position and speed_ref != 0:
        raise ValueError("an LQR with position feedback needs speed_ref = 0 m/s")


def _ptr(ctype: str, array: np.ndarray | None):
    return ffi.NULL if array is None else ffi.cast(ctype, ffi.from_buffer(array))


def _run(
    x0, cfg, params, controller, speed_ref, threads, scalar, arrays, kernel="exact", structs=None
):
    """One libtwr rollout of ``cfg`` into ``arrays``; ``structs`` the C robot and controller
    built already (by :func:`_structs`), else built here."""
    L = _lib()
    if kernel not in KERNELS:
        raise ValueError(f"kernel must be one of {tuple(KERNELS)}; got {kernel!r}")
    check_reference(controller, speed_ref)
    if not (
        isinstance(threads, int | np.integer)
        and not isinstance(threads, bool)
        and 1 <= threads <= 64
    ):
        raise ValueError(f"threads must be an integer in [1, 64]; got {threads!r}")
    x0 = c_states(x0, "x0 (initial_state)")
    for key, array in arrays.items():  # outputs: allocated here, checked all the same
        if not (array.flags.c_contiguous and array.flags.writeable and len(array) == len(x0)):
            raise ValueError(f"output {key} must be a writeable C array of {len(x0)} rows")
    out = ffi.new("twr_rollout_output *")
    out.states = _ptr("twr_real *", arrays.get("states"))
    out.torques = _ptr("twr_real *", arrays.get("torques"))
    out.saturated = _ptr("unsigned char *", arrays.get("saturated"))
    out.status = _ptr("int *", arrays.get("status"))
    out.end_step = _ptr("long *", arrays.get("end_step"))
    out.final_state = _ptr("twr_real *", arrays.get("final_state"))
    out.metrics = _ptr("twr_real *", arrays.get("metrics"))
    out.metrics_carry = _ptr("twr_real *", arrays.get("metrics_carry"))
    robot, ctrl = structs or _structs(params, controller)
    xp = ffi.cast("twr_real *", ffi.from_buffer(x0))
    n = x0.shape[0]
    if scalar:
        code = L.twr_rollout_scalar(robot, ctrl, cfg, n, xp, out)
    else:
        code = L.twr_rollout_threads(robot, ctrl, cfg, n, xp, out, int(threads), KERNELS[kernel])
    _check(code, "rollout")


def step_metrics(metrics: np.ndarray) -> dict:
    """The step metrics of libtwr's [N][TWR_N_METRICS] array: :data:`twr.sim.stepmetrics.FIELDS`
    -> (N,) arrays (its last column, the stiff steps behind ``SimStatus.NUMERICAL``, is the
    library's own: the kernels set that status themselves)."""
    return dict(zip(FIELDS, metrics[:, : len(FIELDS)].T.copy(), strict=True))


def _structs(params, controller) -> tuple:
    """The C robot (``twr_params``) and controller of a rollout."""
    return c_params(params), c_controller(controller)


def _long_array(n):
    return np.zeros(n, dtype=np.dtype(f"i{ffi.sizeof('long')}"))


def rk4_batch(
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
    threads: int = 1,
    scalar: bool = False,
    kernel: str = "exact",
    plant: str = "paper",
):
    """The C twin of :func:`twr.sim.engines.numpy_rk4.run`: the same loop, the result tuple
    ``(t, states, torques, saturated, status, end_time, metrics)`` (``metrics``: the
    step-accumulated metrics, :data:`twr.sim.stepmetrics.FIELDS` -> (N,) arrays, the
    controller's V and the contact forces included; a member whose fall or non-finite state
    follows :data:`twr.sim.numerics.STIFF_STEPS` stiff steps ends ``SimStatus.NUMERICAL``, as
    on the numpy engine).

    ``threads`` splits the batch over POSIX threads (identical results); ``scalar`` runs
    the plain scalar loop instead of the SIMD-lane kernel (identical results, slower);
    ``kernel="fast"`` runs the fast kernel (about 2.5x faster, agrees to FAST_KERNEL). The
    horizon runs in chunks (:mod:`twr.sim.chunking`: identical results), so Ctrl-C stops it.
    ``plant`` is a plant with a libtwr code, or its name (the fast kernel runs both plants
    and the three laws).
    """
    x0 = c_states(x0, "x0 (initial_state)")
    cfg = _config(dt, n_steps, speed_ref, torque_limit, hold_steps, record_every, fall_angle, plant)
    exact = kernel == "exact"
    n_rec = int(_lib().twr_rollout_n_records(cfg))
    n_metrics = int(_lib().TWR_N_METRICS)
    structs = _structs(params, controller)

    def chunk(x, m, every, carry=None):
        chunk_cfg = _chunk_config(cfg, m, every)
        k = int(_lib().twr_rollout_n_records(chunk_cfg))
        arrays = {
            "states": np.empty((len(x), k, 4)),
            "torques": np.empty((len(x), k)),
            "saturated": np.zeros((len(x), k), dtype=np.uint8),
            "status": np.zeros(len(x), dtype=np.intc),
            "end_step": _long_array(len(x)),
            "final_state": np.empty((len(x), 4)),
        }
        if carry is not None:
            arrays["metrics"] = np.empty((len(x), n_metrics))
            arrays["metrics_carry"] = np.ascontiguousarray(carry["metrics_carry"])
        _run(x, chunk_cfg, params, controller, speed_ref, threads, scalar, arrays, kernel, structs)
        return arrays

    unit = 1 if hold_steps is None else cfg.hold_steps
    # the accumulators go on from chunk to chunk (a zero row starts a member afresh); the fast
    # kernel accumulates none (with a metrics array libtwr would run the exact one instead)
    carry = None
    if exact:
        carry = {
            "metrics": np.full((len(x0), n_metrics), np.nan),
            "metrics_carry": np.zeros((len(x0), int(_lib().TWR_N_CARRY))),
        }
    out = run_in_chunks(x0, cfg.n_steps, cfg.record_every, unit, chunk, n_rec, carry)
    t = np.arange(n_rec) * (dt * record_every)
    return (
        t,
        out["states"],
        out["torques"],
        out["saturated"].astype(bool),
        out["status"].astype(np.int8),
        out["end_step"] * dt,
        # the fast kernel does not accumulate: no step metrics (the samples serve instead)
        step_metrics(out["metrics"]) if exact else None,
    )


def rollout_final(
    x0,
    *,
    params,
    controller,
    t_final: float,
    dt: float = 1e-3,
    speed_ref: float = 0.0,
    torque_limit: float | None = None,
    control_period: float | None = None,
    fall_angle: float = math.pi / 2,
    threads: int = 1,
    scalar: bool = False,
    kernel: str = "exact",
    plant: str = "paper",
):
    """End of every member only (no samples): ``(status, end_time, final_state)``, the
    fast path of region-of-attraction grids. Arguments as :func:`twr.sim.simulate.simulate`,
    ``threads``, ``scalar``, ``kernel`` and ``plant`` as :func:`rk4_batch`; run in chunks like
    it."""
    x0 = c_states(x0, "x0 (initial_state)")
    dt = c_scalar(dt, "dt", "s", positive=True)
    if dt > MAX_DT:
        raise ValueError(f"dt must be at most {MAX_DT:g} s; got {dt!r}")
    steps = c_scalar(t_final, "t_final", "s", positive=True) / dt
    if not steps <= 2**62:
        raise ValueError(f"t_final / dt must be at most 2^62 steps; got {steps:.3g}")
    n_steps = int(round(steps))
    if n_steps < 1:
        raise ValueError(f"t_final must be at least dt = {dt:g} s; got {t_final!r}")
    hold = None
    if control_period is not None:
        period = c_scalar(control_period, "control_period", "s", positive=True)
        hold = round(period / dt) if period / dt <= 2**62 else 0
        if hold < 1 or not math.isclose(hold * dt, period, rel_tol=1e-9):
            raise ValueError(
                f"control_period must be a positive multiple of dt = {dt:g} s, at most "
                f"2^62 steps; got {control_period!r}"
            )
    speed_ref = c_scalar(speed_ref, "speed_ref", "m/s")
    cfg = _config(dt, n_steps, speed_ref, torque_limit, hold, 1, fall_angle, plant)
    structs = _structs(params, controller)

    def chunk(x, m, _every):
        chunk_cfg = _chunk_config(cfg, m, max(m, 1))
        arrays = {
            "status": np.zeros(len(x), dtype=np.intc),
            "end_step": _long_array(len(x)),
            "final_state": np.empty((len(x), 4)),
        }
        _run(x, chunk_cfg, params, controller, speed_ref, threads, scalar, arrays, kernel,
             structs)  # fmt: skip
        return arrays

    out = run_in_chunks(x0, n_steps, max(n_steps, 1), hold or 1, chunk)
    return out["status"], out["end_step"] * dt, out["final_state"]


def _rows(states, name: str = "states") -> np.ndarray:
    return c_states(states, name)


def control(controller, states, speed_ref: float = 0.0):
    """(torque N m, ControlStatus codes) of the C law (``twr_control``) at each state."""
    L, ctrl = _lib(), c_controller(controller)
    rows = _rows(states)
    speed_ref = c_scalar(speed_ref, "speed_ref", "m/s")
    torque = ffi.new("twr_real *")
    out_t, out_s = np.empty(len(rows)), np.empty(len(rows), dtype=np.int8)
    for i, row in enumerate(rows):
        out_s[i] = L.twr_control(ctrl, ffi.new("twr_real[4]", row.tolist()), speed_ref, torque)
        out_t[i] = torque[0]
    return out_t, out_s


def _lfb_each(controller, rows, reference, fn, cast, names=("states", "speed_ref")):
    # keep the owner alive: ffi.addressof does not, and the struct was freed under the loop
    owner = c_controller(controller)
    lfb = ffi.addressof(owner.lfb)
    reference = c_scalar(reference, names[1])
    return np.array(
        [
            cast(fn(lfb, ffi.new("twr_real[4]", r.tolist()), reference))
            for r in _rows(rows, names[0])
        ]
    )


def lfb_v(controller: LFBController, nstates, qp_ref: float = 0.0) -> np.ndarray:
    """The unguarded normalised law v of eq. 16 (``twr_lfb_v``) at normalised states."""
    return _lfb_each(controller, nstates, qp_ref, _lib().twr_lfb_v, float, ("nstates", "qp_ref"))


def lfb_v1(controller: LFBController, states, speed_ref: float = 0.0) -> np.ndarray:
    """V1 (``twr_lfb_v1``) at physical states."""
    return _lfb_each(controller, states, speed_ref, _lib().twr_lfb_v1, float)


def lfb_in_region(controller: LFBController, states, speed_ref: float = 0.0) -> np.ndarray:
    """The Omega_1 monitor (``twr_lfb_in_region``) at physical states."""
    return _lfb_each(controller, states, speed_ref, _lib().twr_lfb_in_region, bool)


def _plant_each(fn, params, states, torques, *extra) -> np.ndarray:
    p, out = c_params(params), ffi.new("twr_real[4]")
    rows = _rows(states)
    try:
        torques = np.broadcast_to(real_array(torques, "torques", finite=False), len(rows))
    except ValueError:
        raise ValueError(
            f"torques must be a number or one per state ({len(rows)}); got shape "
            f"{np.shape(torques)}"
        ) from None
    result = np.empty_like(rows)
    for i, (row, torque) in enumerate(zip(rows, torques, strict=True)):
        fn(p, ffi.new("twr_real[4]", row.tolist()), float(torque), *extra, out)
        result[i] = list(out)
    return result


def dynamics(params: RobotParams, states, torques) -> np.ndarray:
    """``twr_dynamics`` at each (state, torque)."""
    return _plant_each(_lib().twr_dynamics, params, states, torques)


def rk4_step(params: RobotParams, states, torques, dt: float) -> np.ndarray:
    """``twr_rk4_step`` (torque held over the step) at each (state, torque)."""
    return _plant_each(
        _lib().twr_rk4_step,
        params,
        states,
        torques,
        c_scalar(dt, "dt", "s", positive=True, high=MAX_STEP_S),
    )
