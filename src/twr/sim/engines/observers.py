"""What every engine observes at each integration step besides the state: the controller's
Lyapunov function and the wheel-ground forces (:mod:`twr.hardware.contact`), handed to
:class:`twr.sim.stepmetrics.StepAccumulator` (or :func:`twr.sim.stepmetrics.series_metrics`)."""

from __future__ import annotations

from twr.hardware.contact import contact_forces
from twr.sim.loop import LoopSpec

__all__ = ["step_observers"]


def step_observers(spec: LoopSpec) -> dict:
    """``lyapunov(states)`` (the controller's V at the speed reference, dimensionless) and
    ``contact(states, torques)`` ((F_t, F_n) in N on the spec's plant) for N states."""

    def lyapunov(states):
        return spec.controller.lyapunov(states, spec.speed_ref)

    def contact(states, torques):
        return contact_forces(spec.params, states, torques, spec.plant)

    return {"lyapunov": lyapunov, "contact": contact}
