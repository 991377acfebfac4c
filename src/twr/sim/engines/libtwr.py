"""The C engine: libtwr's batched RK4 (``csrc/``) through the binding :mod:`twr.sim.c.binding`.

The same fixed-step method as :mod:`twr.sim.engines.numpy_rk4` in the same operation order, so
the two agree to ``C_VS_PYTHON``. It implements both plants (the paper's and the reaction
plant), the exact :class:`~twr.controllers.lfb.LFBController`,
:class:`~twr.controllers.lfb_reaction.LFBReactionController` and
:class:`~twr.controllers.lqr.LQRController` laws, and the hardware of the sampled loop
(:mod:`twr.sim.engines.libtwr_sensed`): the sensor model's noise and delay, the instruments read
through the complementary or Kalman filter, and the DC motors.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from twr.plants import PLANT_CODES, get_plant
from twr.plants.model import dynamics
from twr.sim.c import binding as cengine
from twr.sim.engines.libtwr_sensed import ESTIMATORS, needs_sensed, run_sensed
from twr.sim.engines.observers import step_observers
from twr.sim.loop import EngineResult, LoopSpec, SimStatus
from twr.sim.numerics import STIFF_STEPS, stiff_steps
from twr.sim.stepmetrics import EXTRA_FIELDS, record_extras

__all__ = ["run", "unsupported", "usable", "PLANTS", "EXTRAS_MAX_SAMPLES"]

#: Plant models that libtwr implements.
PLANTS = tuple(PLANT_CODES)
#: libtwr accumulates the integrals, peaks and settling times itself; the Lyapunov and contact
#: metrics (:data:`twr.sim.stepmetrics.EXTRA_FIELDS`) come from a second run recorded at every
#: step, in groups of members of at most this many member-steps (about 50 MB of record each).
EXTRAS_MAX_SAMPLES = 10**6


def unsupported(controller, plant="paper", estimator=None) -> str:
    """Why the C engine cannot run this loop of ``controller`` on ``plant`` (a name or a
    :class:`~twr.plants.Plant`) through ``estimator`` ("" when it can), whether or not it is
    built: it runs every sensor model and motor."""
    if estimator is not None and type(estimator) not in ESTIMATORS:
        names = ", ".join(e.__name__ for e in ESTIMATORS)
        return (
            f"engine='c' implements the estimators {names} only; got "
            f"{type(estimator).__name__} (use engine='numpy')"
        )
    try:
        plant = get_plant(plant)
    except ValueError as exc:
        return str(exc)
    if not plant.has("c"):
        return f"engine='c' implements the plants {PLANTS} only; got plant={plant.name!r}"
    if not cengine.supports(controller):
        return (
            f"engine='c' implements {', '.join(c.__name__ for c in cengine.CONTROLLERS)} only; "
            f"got {type(controller).__name__} (use engine='numpy' or 'auto')"
        )
    return ""


def usable(controller, plant="paper", estimator=None) -> bool:
    """Whether the C engine is built and implements this loop (:func:`unsupported`)."""
    return cengine.available() and not unsupported(controller, plant, estimator)


def run(x0: np.ndarray, spec: LoopSpec) -> EngineResult:
    """libtwr's RK4 of the closed loop ``spec`` from the (N, 4) physical states ``x0``.

    Raises
    ------
    ValueError
        When the C engine does not implement the spec (see :func:`unsupported`).
    """
    reason = unsupported(spec.controller, spec.plant, spec.estimator)
    if reason:
        raise ValueError(reason)
    result = _run(x0, spec)
    extras, numerical = _every_step_extras(x0, spec, result.status)
    status = np.where(numerical, np.int8(SimStatus.NUMERICAL), result.status).astype(np.int8)
    return result._replace(metrics={**result.metrics, **extras}, status=status)


def _every_step_extras(x0: np.ndarray, spec: LoopSpec, status: np.ndarray):
    """:data:`EXTRA_FIELDS` of every member from the same loop recorded at every step (the
    run is deterministic: the same steps), a group of members at a time; and which members
    that fell or went non-finite had the numpy engine's stiff steps before (NUMERICAL)."""
    fine = replace(spec, record_every=1)
    per_group = max(1, EXTRAS_MAX_SAMPLES // (spec.n_steps + 1))
    if needs_sensed(spec):  # member i draws its noise by its index: keep the batch whole
        per_group = x0.shape[0]
    parts, numerical = [], np.zeros(x0.shape[0], dtype=bool)
    for lo in range(0, x0.shape[0], per_group):
        r = _run(x0[lo : lo + per_group], fine)
        parts.append(
            record_extras(r.t, r.states, r.torques, spec.speed_ref, **step_observers(spec))
        )
        ended = np.isin(status[lo : lo + per_group], (SimStatus.FELL, SimStatus.NONFINITE))
        if ended.any() and not needs_sensed(spec):
            rows = np.flatnonzero(ended)
            numerical[lo + rows] = _stiff_before_end(r.states[rows], r.torques[rows], spec)
    return {k: np.concatenate([p[k] for p in parts]) for k in EXTRA_FIELDS}, numerical


def _stiff_before_end(states: np.ndarray, torques: np.ndarray, spec: LoopSpec) -> np.ndarray:
    """The numpy engine's stiffness count (:class:`twr.sim.numerics.StiffnessMonitor`) over the
    recorded steps of members (M, K, 4): the stages again from each step's state, with the
    law at each stage (continuous) or the step's held torque (sampled)."""
    dt = spec.dt
    shape = states[:, :-1].shape
    x = states[:, :-1].reshape(-1, 4)
    live = np.all(np.isfinite(x), axis=-1) & np.isfinite(torques[:, :-1].reshape(-1))
    x = np.where(live[:, None], x, 0.0)

    def f(s, held):
        torque = held
        if spec.control_period is None:
            torque = spec.saturate(spec.controller(s, spec.speed_ref).torque)[0]
        return dynamics(spec.params, s, torque, spec.plant)

    held = np.where(live, torques[:, :-1].reshape(-1), 0.0)
    with np.errstate(all="ignore"):
        k1 = f(x, held)
        k2 = f(x + 0.5 * dt * k1, held)
        k3 = f(x + 0.5 * dt * k2, held)
    stiff = (stiff_steps(x, k1, k2, k3, dt) & live).reshape(shape[:2])
    return np.sum(stiff, axis=1) >= STIFF_STEPS


def _run(x0: np.ndarray, spec: LoopSpec) -> EngineResult:
    if needs_sensed(spec):  # noise and delay, instruments and estimator, motors
        return EngineResult(*run_sensed(x0, spec))
    return EngineResult(
        *cengine.rk4_batch(
            x0,
            spec.dt,
            spec.n_steps,
            spec.record_every,
            params=spec.params,
            controller=spec.controller,
            speed_ref=spec.speed_ref,
            torque_limit=spec.torque_limit,
            hold_steps=spec.hold_steps,
            fall_angle=spec.fall_angle,
            threads=spec.threads,
            plant=spec.plant,
        )
    )
