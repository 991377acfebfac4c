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

import numpy as np

from twr.plants import PLANT_CODES, get_plant
from twr.sim.c import binding as cengine
from twr.sim.engines.libtwr_sensed import ESTIMATORS, needs_sensed, run_sensed
from twr.sim.loop import EngineResult, LoopSpec

__all__ = ["run", "unsupported", "usable", "PLANTS"]

#: Plant models that libtwr implements.
PLANTS = tuple(PLANT_CODES)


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
    """libtwr's RK4 of the closed loop ``spec`` from the (N, 4) physical states ``x0``: one
    rollout, whose kernel accumulates every step metric (:data:`twr.sim.stepmetrics.FIELDS`,
    the controller's V and the contact forces included) and the stiffness count that ends a
    member as ``SimStatus.NUMERICAL`` (:mod:`twr.sim.numerics`), whatever is recorded.

    Raises
    ------
    ValueError
        When the C engine does not implement the spec (see :func:`unsupported`).
    """
    reason = unsupported(spec.controller, spec.plant, spec.estimator)
    if reason:
        raise ValueError(reason)
    return _run(x0, spec)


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
