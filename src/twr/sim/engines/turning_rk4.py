"""The numpy engine of the turning loop (:class:`twr.sim.turning_loop.TurningLoop`):
fixed-step classical RK4 of the full state (s, v, theta, thetadot, psi, psidot, X, Y),
vectorised over the batch, with the law evaluated at every stage.

A time reference is evaluated at each stage's time; a sampled one (a tracker) at its instants
and held. At every step each member's metrics are accumulated
(:class:`twr.sim.turning_metrics.TurningAccumulator`), and a wheel that leaves the floor, or
slips with a friction coefficient, ends the member at that step; a fall or a non-finite state
ends it after the step, NUMERICAL when RK4's own stages said the step was beyond its
stability region (:class:`twr.sim.numerics.StiffnessMonitor`).
"""

from __future__ import annotations

import numpy as np

from twr.controllers.base import ControlStatus
from twr.plants import turning
from twr.plants.turning import FULL_STATE_SIZE, THETA
from twr.sim.numerics import StiffnessMonitor
from twr.sim.turning_loop import TurningLoop, TurningResult, TurningStatus
from twr.sim.turning_metrics import TurningAccumulator

__all__ = ["run", "accumulator", "end_status"]


def accumulator(spec: TurningLoop, n: int) -> TurningAccumulator:
    """The metrics accumulator of ``n`` members of ``spec``."""
    return TurningAccumulator(
        n, spec.params, path=spec.path, mu=spec.mu, lyapunov=spec.controller.lyapunov
    )


def end_status(x: np.ndarray, fall_angle: float) -> np.ndarray:
    """Status of each member of the states (N, 8) (COMPLETED: still running)."""
    status = np.full(x.shape[0], TurningStatus.COMPLETED, dtype=np.int8)
    status[np.abs(x[:, THETA]) >= fall_angle] = TurningStatus.FELL
    status[~np.all(np.isfinite(x), axis=1)] = TurningStatus.NONFINITE
    return status


def run(x0: np.ndarray, spec: TurningLoop) -> TurningResult:
    """Fixed-step RK4 of the turning loop ``spec`` from the (N, 8) full states ``x0``."""
    params, dt, n_steps = spec.params, spec.dt, spec.n_steps
    n, every, hold = x0.shape[0], spec.record_every, spec.hold_steps
    k_rec = spec.n_records
    states = np.full((n, k_rec, FULL_STATE_SIZE), np.nan)
    torques = np.full((n, k_rec, 2), np.nan)
    saturated = np.zeros((n, k_rec, 2), dtype=bool)
    refs = np.full((n, k_rec, 2), np.nan)
    status = np.full(n, TurningStatus.COMPLETED, dtype=np.int8)
    end_step = np.full(n, n_steps)
    alive = np.ones(n, dtype=bool)
    acc = accumulator(spec, n)
    stiffness = StiffnessMonitor(n, dt)
    reference = spec.reference.start(n)
    x = np.array(x0, dtype=float)

    def references(t, held):
        if held is not None:
            return held
        speed, yaw_rate = spec.reference.at(t)
        return np.stack([np.full(n, speed), np.full(n, yaw_rate)], axis=-1)

    def rates(state, r):
        tau, _, code = spec.torques(state, r[:, 0], r[:, 1])
        return turning.derivatives(params, state, tau[:, 0], tau[:, 1]), code

    def end(mask, code, k):
        status[mask] = code if np.ndim(code) == 0 else code[mask]
        end_step[mask] = k
        alive[mask] = False

    held = None
    with np.errstate(invalid="ignore", over="ignore", divide="ignore"):
        start = end_status(x, spec.fall_angle)
        end(start != 0, start, 0)
        acc.add(0.0, start != 0, x)
        for k in range(n_steps + 1):
            t = k * dt
            if hold is not None and k % hold == 0:
                sample = reference.sample(t, x)
                held = np.stack([sample.speed, sample.yaw_rate], axis=-1)
                arrived = alive & sample.done
                if np.any(arrived):
                    end(arrived, TurningStatus.ARRIVED, k)
                    acc.add(t, arrived, x, None, held)
            r = references(t, held)
            tau, sat, code = spec.torques(x, r[:, 0], r[:, 1])
            bad = alive & (code != ControlStatus.OK)
            if np.any(bad):
                end(
                    bad,
                    np.where(
                        code == ControlStatus.SINGULAR,
                        TurningStatus.SINGULAR,
                        TurningStatus.NONFINITE,
                    ).astype(np.int8),
                    k,
                )
                acc.add(t, bad, x, None, r)
            k1 = turning.derivatives(params, x, tau[:, 0], tau[:, 1])
            lifted, slipped = acc.add(t, alive, x, tau, r, k1)
            if k % every == 0:
                j = k // every
                keep = alive | (end_step == k)
                states[keep, j] = x[keep]
                torques[alive, j], saturated[alive, j] = tau[alive], sat[alive]
                refs[keep, j] = r[keep]
            # a wheel off the floor or slipping: the model ends here, after this step's state
            if spec.end_at_contact_loss and np.any(lifted | slipped):
                end(lifted, TurningStatus.LIFTED_OFF, k)
                end(slipped & ~lifted, TurningStatus.SLIPPED, k)
            if k == n_steps or not np.any(alive):
                break
            r2 = references(t + 0.5 * dt, held)
            k2, c2 = rates(x + 0.5 * dt * k1, r2)
            k3, c3 = rates(x + 0.5 * dt * k2, r2)
            k4, c4 = rates(x + dt * k3, references(t + dt, held))
            first = np.where(c2 != 0, c2, np.where(c3 != 0, c3, c4))
            stage_bad = alive & (first != 0)
            if np.any(stage_bad):
                code_of = np.where(
                    first == ControlStatus.SINGULAR, TurningStatus.SINGULAR, TurningStatus.NONFINITE
                ).astype(np.int8)
                end(stage_bad, code_of, k)
            stiffness.step(x, k1, k2, k3)
            x_new = x + (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
            x = np.where(alive[:, None], x_new, x)
            after = end_status(x, spec.fall_angle)
            after[(after != 0) & stiffness.numerical()] = TurningStatus.NUMERICAL
            ended = alive & (after != 0)
            if np.any(ended):
                end(ended, after, k + 1)
                acc.add(t + dt, ended, x, None, references(t + dt, held))
                if (k + 1) % every == 0:
                    states[ended, (k + 1) // every] = x[ended]
    return TurningResult(
        spec.record_times, states, torques, saturated, refs, status, end_step * dt, acc.result()
    )
