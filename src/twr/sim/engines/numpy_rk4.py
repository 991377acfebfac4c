"""The numpy engine: fixed-step classical RK4, vectorised over the batch.

The readable reference of the fixed-step method; the C engine (:mod:`twr.sim.engines.libtwr`)
repeats its operation order. The law is evaluated at every RK4 stage (continuous) or held
over each control period (sampled, with the spec's sensor model, or its instruments read
through its estimator), and each member ends with its own :class:`~twr.sim.loop.SimStatus`.
A push (``spec.push``) makes the velocities jump at the start of its step.
With a motor (:mod:`twr.hardware.motor`) the held command is the driver's voltage and the torque
follows from it at every stage. The C engine repeats this loop with the hardware in
:mod:`twr.sim.engines.libtwr_sensed`.
"""

from __future__ import annotations

import numpy as np

from twr.controllers.base import ControlStatus
from twr.hardware.estimators import start_feedback
from twr.hardware.motor import MotorDrive
from twr.hardware.sensing import DelayLine
from twr.plants.model import STATE_SIZE, dynamics
from twr.sim.engines.observers import step_observers
from twr.sim.loop import EngineResult, LoopSpec, SimStatus, sim_status, terminal_status
from twr.sim.numerics import StiffnessMonitor
from twr.sim.stepmetrics import StepAccumulator

__all__ = ["run"]


def run(x0: np.ndarray, spec: LoopSpec) -> EngineResult:
    """Fixed-step RK4 of the closed loop ``spec`` from the (N, 4) physical states ``x0``."""
    params, controller, plant = spec.params, spec.controller, spec.plant
    speed_ref, dt, n_steps = spec.speed_ref, spec.dt, spec.n_steps
    record_every, hold_steps, fall_angle = spec.record_every, spec.hold_steps, spec.fall_angle
    n = x0.shape[0]
    n_rec = spec.n_records
    t = spec.record_times
    states = np.full((n, n_rec, STATE_SIZE), np.nan)
    torques = np.full((n, n_rec), np.nan)
    saturated = np.zeros((n, n_rec), dtype=bool)
    status = np.full(n, SimStatus.COMPLETED, dtype=np.int8)
    end_step = np.full(n, n_steps)
    alive = np.ones(n, dtype=bool)
    x = x0.copy()
    acc = StepAccumulator(n, speed_ref, **step_observers(spec))
    # a run that leaves RK4's stability region on its way (not at the upright, which the
    # caller checks) ends numerically, not as a fall
    stiffness = StiffnessMonitor(n, dt)

    # With motors the held command is the driver's voltage, and the torque follows from it
    # and the state (back-EMF, current limit) at every stage.
    drive = None if spec.motor is None else MotorDrive(spec.motor, params, n)

    def control(state):
        out = controller(state, speed_ref)
        torque, sat = spec.saturate(out.torque)
        request = torque
        if drive is not None:
            torque, at_supply = drive.command(torque, state)
            sat = sat | at_supply
        return torque, sat, out.status, request

    def applied(state, command):
        return command if drive is None else drive.torque(command, state)[0]

    def f(state, command):
        return dynamics(params, state, applied(state, command), plant)

    held = None
    sensor = spec.sensor
    if sensor is not None:
        noise = sensor.noise(n, n_steps // hold_steps + 1)
    feedback = None
    if spec.estimator is not None:  # instruments -> estimator -> controller
        n_samples = n_steps // hold_steps + 1
        feedback = start_feedback(
            spec.estimator,
            spec.instruments,
            params,
            spec.control_period,
            n,
            n_samples,
            spec.motor,
            plant,
        )
    if sensor is not None or feedback is not None:
        idle = (np.zeros(n), np.zeros(n, dtype=bool), np.zeros(n, dtype=np.int8), np.zeros(n))
        delay_line = DelayLine(0 if sensor is None else sensor.delay_periods, idle)
    with np.errstate(invalid="ignore", over="ignore", divide="ignore"):
        start = terminal_status(x, fall_angle)
        push_step = spec.push_step
        for k in range(n_steps + 1):
            if k == push_step:  # the velocities jump before anything sees this step's state
                x = np.where(alive[:, None], spec.pushed(x), x)
            if k == 0:
                status[start != 0] = start[start != 0]
                end_step[start != 0] = 0
                alive &= start == 0
                acc.add(0.0, start != 0, x)
            if hold_steps is None:
                held = control(x)
            elif k % hold_steps == 0:
                if feedback is not None:  # what the instruments read now, through the estimator
                    before = idle if held is None else held
                    rates = f(x, before[0])
                    # what the firmware commanded: the torque, or the motors' voltage
                    command = before[3] if drive is None else before[0]
                    seen = feedback.observe(x, rates[:, 1], rates[:, 3], command)
                    held = delay_line.push(control(seen))
                elif sensor is None:
                    held = control(x)
                else:  # the law sees a noisy sample; its torque arrives `delay` periods later
                    held = delay_line.push(control(x + noise[:, k // hold_steps]))
            torque, sat, ctrl_status = held[:3]
            singular = alive & (ctrl_status != ControlStatus.OK)
            if np.any(singular):
                status[singular] = sim_status(ctrl_status)[singular]
                end_step[singular] = k
                alive &= ~singular
                acc.add(k * dt, singular, x)
            # the torque the motors apply (with them, the held command is a voltage)
            now = applied(x, torque)
            acc.add(k * dt, alive, x, now)
            if k % record_every == 0:
                j = k // record_every
                states[alive, j] = x[alive]
                shown_sat = sat if drive is None else sat | drive.torque(torque, x)[1]
                torques[alive, j] = now[alive]
                saturated[alive, j] = shown_sat[alive]
                # the state at which a member ended is its last sample
                ended_now = end_step == k
                states[ended_now, j] = x[ended_now]
            if k == n_steps or not np.any(alive):
                break
            if hold_steps is None:
                k1 = f(x, torque)
                t2, _, s2, _ = control(x + 0.5 * dt * k1)
                k2 = f(x + 0.5 * dt * k1, t2)
                t3, _, s3, _ = control(x + 0.5 * dt * k2)
                k3 = f(x + 0.5 * dt * k2, t3)
                t4, _, s4, _ = control(x + dt * k3)
                k4 = f(x + dt * k3, t4)
                first = np.where(s2 != 0, s2, np.where(s3 != 0, s3, s4))  # as the C kernels
                stage_bad = alive & (first != 0)
                if np.any(stage_bad):
                    status[stage_bad] = sim_status(first)[stage_bad]
                    end_step[stage_bad] = k
                    alive &= ~stage_bad
            else:
                k1 = f(x, torque)
                k2 = f(x + 0.5 * dt * k1, torque)
                k3 = f(x + 0.5 * dt * k2, torque)
                k4 = f(x + dt * k3, torque)
            if drive is not None:
                drive.advance(held[0], x, dt)
            stiffness.step(x, k1, k2, k3)
            x_new = x + (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
            x = np.where(alive[:, None], x_new, x)
            after = terminal_status(x, fall_angle)
            after[(after != 0) & stiffness.numerical()] = SimStatus.NUMERICAL
            ended = alive & (after != 0)
            if np.any(ended):
                status[ended] = after[ended]
                end_step[ended] = k + 1
                alive &= ~ended
                acc.add((k + 1) * dt, ended, x)
                j_end = (k + 1) // record_every
                if (k + 1) % record_every == 0:
                    states[ended, j_end] = x[ended]
    return EngineResult(t, states, torques, saturated, status, end_step * dt, acc.result())
