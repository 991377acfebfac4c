"""The C engine's sampled loop with the hardware: ``twr_rollout_sensed`` (``twr/twr_sensed.h``).

Python draws every random number exactly as the numpy engine does (the sensor model's noise,
:meth:`twr.hardware.instruments.Instruments.draws`), designs the Kalman filter
(:func:`twr.hardware.estimators.kalman_design`) and folds the motor's constants; C runs the loop
with the semantics of :func:`twr.sim.engines.numpy_rk4.run`, members in the lanes of a batch
(``scalar=True``: one member at a time, the plain loop ``twr_rollout_sensed_scalar``, the same
bits), so both engines give the same noisy, delayed, estimated trajectories.
"""

from __future__ import annotations

import math

import numpy as np

from twr.hardware.estimators import ComplementaryFilter, KalmanFilter, kalman_design
from twr.sim.c import binding as cengine
from twr.sim.c.binding import (
    _check,
    _config,
    _lib,
    _long_array,
    _ptr,
    c_controller,
    c_params,
    check_reference,
    ffi,
)

__all__ = [
    "ESTIMATORS",
    "needs_sensed",
    "run_sensed",
    "c_motor",
    "c_kalman",
    "motor_constants",
    "complementary_constants",
]

#: The estimators the C engine implements (exactly these classes), by ``twr_estimator_kind``.
ESTIMATORS = {ComplementaryFilter: 1, KalmanFilter: 2}


def needs_sensed(spec) -> bool:
    """Whether ``spec`` runs through ``twr_rollout_sensed`` (a sensor, instruments, motor)."""
    return spec.sensor is not None or spec.estimator is not None or spec.motor is not None


def motor_constants(motor, dt: float) -> dict:
    """The fields of ``twr_motor`` for a :class:`~twr.hardware.motor.MotorModel` at the RK4 step
    ``dt`` (the shared vectors write the same numbers)."""
    inductive = motor.inductance > 0.0
    return {
        "torque_per_amp": motor.wheel_torque_per_amp,
        "emf_per_speed": motor.back_emf_per_wheel_speed,
        "resistance": motor.resistance,
        "current_limit": motor.current_limit,
        "supply_voltage": motor.supply_voltage,
        "inductive": int(inductive),
        # the decay of MotorModel.current_after over one step
        "decay": math.exp(-dt * motor.resistance / motor.inductance) if inductive else 0.0,
    }


def complementary_constants(estimator, radius: float, period: float, height: float) -> dict:
    """The fields of ``twr_complementary_config`` for a
    :class:`~twr.hardware.estimators.ComplementaryFilter` at the control ``period``."""
    blend, speed_blend = estimator.blends(period)
    return {
        "period": period,
        "radius": radius,
        "height": height,
        "blend": blend,
        "speed_blend": speed_blend,
        "bias_gain": estimator.bias_gain,
        "compensate": int(estimator.compensate),
    }


def c_motor(motor, dt: float):
    """A filled ``twr_motor *`` for a :class:`~twr.hardware.motor.MotorModel` at the RK4 step
    ``dt``."""
    return ffi.new("twr_motor *", motor_constants(motor, dt))


def c_kalman(design: dict, radius: float, target) -> None:
    """Fill a ``twr_kalman_config`` from the matrices of
    :func:`~twr.hardware.estimators.kalman_design`."""
    for name, rows in (("A", 5), ("C", 3), ("K", 5)):
        matrix = np.asarray(design[name], dtype=float)
        field = getattr(target, name)
        for i in range(rows):
            for j in range(matrix.shape[1]):
                field[i][j] = float(matrix[i, j])
    for name, size in (("B", 5), ("D", 3)):
        column = np.asarray(design[name], dtype=float).reshape(-1)
        field = getattr(target, name)
        for i in range(size):
            field[i] = float(column[i])
    target.radius = radius


#: Member-steps of one call of ``twr_rollout_sensed`` (a fraction of a second): a run is
#: cut into calls of whole members, so Ctrl-C stops it between two (results do not change).
CALL_STEPS = 2_000_000


def _feedback(spec, ss, n: int, n_samples: int) -> tuple[str, np.ndarray] | None:
    """The estimator into ``ss``; the random numbers of the run: ("noise", the sensor model's
    noise) or ("draws", the instruments' draws), each (n, n_samples, 4), or None."""
    period, params = spec.control_period, spec.params
    if spec.estimator is None:
        if spec.sensor is not None and any(spec.sensor.noise_std):
            return "noise", np.ascontiguousarray(spec.sensor.noise(n, n_samples))
        return None
    ins = spec.instruments
    ss.estimator = ESTIMATORS[type(spec.estimator)]
    ss.instruments.accel_height = ins.accelerometer.height
    ss.instruments.encoder_step = ins.encoder.resolution
    if type(spec.estimator) is KalmanFilter:
        design = kalman_design(
            params, period, ins, spec.estimator.torque_std, spec.motor, spec.plant
        )
        c_kalman(design, params.r, ss.kalman)
    else:
        height = ins.accelerometer.height
        for key, value in complementary_constants(spec.estimator, params.r, period, height).items():
            setattr(ss.complementary, key, value)
    return "draws", np.ascontiguousarray(ins.draws(n, n_samples, period))


def run_sensed(x0: np.ndarray, spec, scalar: bool = False) -> tuple:
    """``twr_rollout_sensed`` of the validated :class:`~twr.sim.loop.LoopSpec` from the (N, 4)
    states ``x0``: the tuple of :func:`twr.sim.c.binding.rk4_batch` (step metrics included).
    ``scalar`` runs the plain loop ``twr_rollout_sensed_scalar`` instead of the lanes (the
    same result, bit for bit; the benchmark's baseline)."""
    lib = _lib()
    rollout = lib.twr_rollout_sensed_scalar if scalar else lib.twr_rollout_sensed
    check_reference(spec.controller, spec.speed_ref)
    x0 = cengine.c_states(x0, "initial_state")
    n, hold = len(x0), spec.hold_steps
    cfg = _config(
        spec.dt,
        spec.n_steps,
        spec.speed_ref,
        spec.torque_limit,
        hold,
        spec.record_every,
        spec.fall_angle,
        spec.plant,
    )
    n_rec = int(lib.twr_rollout_n_records(cfg))
    ss = ffi.new("twr_sensed *")
    ss.n_samples = 0 if hold is None else spec.n_steps // hold + 1
    delay = 0 if spec.sensor is None else int(spec.sensor.delay_periods)
    ss.delay_periods = delay
    line = np.zeros(3 * delay)
    ss.delay_line = _ptr("twr_real *", line) if delay else ffi.NULL
    numbers = _feedback(spec, ss, n, int(ss.n_samples))
    motor = None if spec.motor is None else c_motor(spec.motor, spec.dt)
    ss.motor = ffi.NULL if motor is None else motor
    arrays = {
        "states": np.empty((n, n_rec, 4)),
        "torques": np.empty((n, n_rec)),
        "saturated": np.zeros((n, n_rec), dtype=np.uint8),
        "status": np.zeros(n, dtype=np.intc),
        "end_step": _long_array(n),
        "metrics": np.empty((n, int(lib.TWR_N_METRICS))),
    }
    ctypes = {"saturated": "unsigned char *", "status": "int *", "end_step": "long *"}
    robot, ctrl = c_params(spec.params), c_controller(spec.controller)
    block = max(1, CALL_STEPS // max(1, spec.n_steps))
    for first in range(0, n, block):
        members = slice(first, min(n, first + block))
        if numbers is not None:
            setattr(ss, numbers[0], _ptr("twr_real *", numbers[1][members]))
        out = ffi.new("twr_rollout_output *")
        for key, array in arrays.items():
            setattr(out, key, _ptr(ctypes.get(key, "twr_real *"), array[members]))
        out.final_state = out.metrics_carry = ffi.NULL
        x = x0[members]
        start = ffi.cast("twr_real *", ffi.from_buffer(x))
        code = rollout(robot, ctrl, cfg, ss, len(x), start, out)
        _check(code, "sensed rollout")
    return (
        spec.record_times,
        arrays["states"],
        arrays["torques"],
        arrays["saturated"].astype(bool),
        arrays["status"].astype(np.int8),
        arrays["end_step"] * spec.dt,
        cengine.step_metrics(arrays["metrics"]),
    )
