"""State estimators of a sampled loop: from gyro, accelerometer and encoder readings
(:mod:`twr.hardware.instruments`) to the state (x, xdot, theta, thetadot) a controller needs.

- :class:`ComplementaryFilter`: the gyro integrated for the pitch, pulled towards the
  accelerometer's tilt ``atan2(-f_fwd, f_up)`` with a time constant, the gyro's bias
  estimated by an integral of the same error; the wheel angle from the encoders plus the
  pitch, the speed from the encoder's difference low-passed with its own time constant. By
  default the body's acceleration at the accelerometer (differences of the speed and of the
  pitch rate) is taken out of the specific force first.
- :class:`KalmanFilter`: the steady-state Kalman filter of the model linearised at the upright
  (:func:`twr.plants.model.linearise`), discretised with a zero-order hold at the control period,
  on the state (x, xdot, theta, thetadot, gyro bias). It measures the gyro (pitch rate plus
  bias), the accelerometer's forward specific force (linearised: ``xddot + h thetaddot - g
  theta``, so it knows that acceleration tilts the accelerometer's reading) and the encoder
  angle ``x / r - theta`` (noise: the quantisation, one count squared over 12). Its process
  noise is a torque disturbance held over each period and the gyro's bias walk.

Both run in the sampled loop of either engine (``simulate(..., instruments=..., estimator=...)``;
the C engine's twins are in ``twr/twr_sensed.h``):
at each control instant sensor -> estimator -> controller. The estimator knows what the
controller commanded over the previous period (what firmware knows): the torque, or with
motors the driver's voltage, which the Kalman filter turns into torque with the motor model
(back-EMF included, the current limit not).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import expm, solve_discrete_are

from twr.hardware.instruments import InstrumentRun, Instruments, Readings
from twr.hardware.motor import MotorModel
from twr.params import RobotParams, finite_real
from twr.plants.model import linearise

__all__ = [
    "Estimator",
    "ComplementaryFilter",
    "KalmanFilter",
    "kalman_design",
    "accel_tilt",
    "EstimatorRun",
    "start_feedback",
]


def _positive(name: str, value, unit: str, allow_zero: bool = False) -> float:
    return finite_real(value, name, unit, positive=not allow_zero, low=0.0 if allow_zero else None)


def accel_tilt(readings: Readings) -> np.ndarray:
    """The naive tilt of the accelerometer, atan2(-f_fwd, f_up), rad (the pitch when the
    robot does not accelerate)."""
    return np.arctan2(-readings.accel_forward, readings.accel_up)


class Estimator:
    """What an estimator provides: ``start`` gives the runtime of a batch, whose
    ``update(readings, command)`` returns the (n, 4) state estimate from the readings and the
    command of the period that ends (torque N m, or with a motor its voltage V)."""

    def start(
        self,
        params: RobotParams,
        period: float,
        instruments: Instruments,
        n: int,
        motor=None,
        plant: str = "paper",
    ):
        """The estimator of ``n`` members (see :class:`EstimatorRun`); ``motor`` (or None)
        is what drives the wheels, the input of ``update`` then being its voltage; ``plant``
        the plant model of an estimator that has one."""
        raise NotImplementedError


@dataclass(frozen=True)
class ComplementaryFilter(Estimator):
    """Complementary filter with gyro-bias integral.

    Parameters
    ----------
    time_constant : float
        Crossover of gyro and accelerometer for the pitch, s.
    bias_gain : float
        Gain of the bias integral, 1/s^2 per rad of pitch error (0: no bias estimate).
    speed_time_constant : float
        Low-pass of the encoder speed, s (0: the raw difference).
    compensate : bool
        Take the body's acceleration at the accelerometer (the encoder speed's and the gyro's
        differences) out of the specific force before taking its tilt (default). Without it
        the tilt is blind to a lean the wheels hold by accelerating: the specific force then
        points along the body.
    """

    time_constant: float = 0.5
    bias_gain: float = 0.5
    speed_time_constant: float = 0.0
    compensate: bool = True

    def __post_init__(self) -> None:
        object.__setattr__(
            self, "time_constant", _positive("time_constant", self.time_constant, "s")
        )
        object.__setattr__(
            self, "bias_gain", _positive("bias_gain", self.bias_gain, "1/s^2", allow_zero=True)
        )
        object.__setattr__(
            self,
            "speed_time_constant",
            _positive("speed_time_constant", self.speed_time_constant, "s", allow_zero=True),
        )
        if not isinstance(self.compensate, bool):
            raise ValueError(f"compensate must be True or False; got {self.compensate!r}")

    def start(self, params, period, instruments, n, motor=None, plant="paper"):
        """The filter of ``n`` members (it uses neither the input nor a plant model)."""
        return _ComplementaryRun(self, params, period, instruments)

    def blends(self, period: float) -> tuple[float, float]:
        """(pitch blend, speed blend) of one update at the control ``period`` (s):
        ``period / (time constant + period)`` of each low-pass."""
        return period / (self.time_constant + period), period / (self.speed_time_constant + period)


class _ComplementaryRun:
    def __init__(self, spec: ComplementaryFilter, params, period: float, instruments):
        self.spec, self.period, self.radius = spec, period, params.r
        self.height = instruments.accelerometer.height
        self.blend, self.speed_blend = spec.blends(period)
        self.theta = None

    def _tilt(self, readings: Readings, rate) -> np.ndarray:
        """The accelerometer's tilt, with the body's acceleration at the mounting point (from
        the encoder speed and the gyro, one period back) taken out when compensating."""
        forward, up = readings.accel_forward, readings.accel_up
        if self.spec.compensate:
            xddot = (self.speed - self.last_speed) / self.period
            thetaddot = (rate - self.last_rate) / self.period
            s, c = np.sin(self.theta), np.cos(self.theta)
            forward = forward - xddot * c - self.height * thetaddot
            up = up - xddot * s + self.height * rate**2
        return np.arctan2(-forward, up)

    def update(self, readings: Readings, command) -> np.ndarray:
        if self.theta is None:  # first reading: the accelerometer's tilt, at rest
            self.theta = accel_tilt(readings)
            self.bias = np.zeros_like(self.theta)
            self.angle, self.speed = readings.wheel_angle.copy(), np.zeros_like(self.theta)
            self.last_speed, self.last_rate = self.speed, readings.gyro
        rate = readings.gyro - self.bias
        wheel_rate = (readings.wheel_angle - self.angle) / self.period + rate
        self.angle = readings.wheel_angle
        self.last_speed = self.speed
        self.speed = self.speed + self.speed_blend * (self.radius * wheel_rate - self.speed)
        tilt = self._tilt(readings, rate)
        self.last_rate = rate
        predicted = self.theta + self.period * rate
        error = tilt - predicted
        self.theta = predicted + self.blend * error
        self.bias = self.bias - self.spec.bias_gain * self.period * error
        x = self.radius * (readings.wheel_angle + self.theta)
        return np.stack([x, self.speed, self.theta, rate], axis=-1)


#: Smallest measurement variance of the Kalman filter (an exact sensor, noise 0, is given
#: this much so that the Riccati equation stays well conditioned): (1e-4 unit)^2.
MIN_VARIANCE = 1e-8


#: Longest control period a filter is designed for, s (a balancing loop samples far faster;
#: past it expm of the model overflows), and the largest torque disturbance, N m.
MAX_PERIOD_S = 1.0
MAX_TORQUE_STD = 1e6


def kalman_design(
    params: RobotParams,
    period: float,
    instruments: Instruments,
    torque_std: float,
    motor: MotorModel | None = None,
    plant: str = "paper",
):
    """The discrete model and steady-state gain of :class:`KalmanFilter` on the linearisation
    of ``plant`` (a key of :data:`twr.plants.PLANTS`: the filter's model is the robot's).

    The input ``u`` is the total torque (N m), or with ``motor`` the driver's voltage (V):
    then the torque is ``2 eta N Kt (V - Ke N w) / R`` with the relative wheel speed ``w =
    xdot / r - thetadot``, linear in the state while the current limit is not reached.

    Returns a dict with ``A`` (5x5), ``B`` (5x1), ``G`` (5x2, the process-noise input: torque
    disturbance held over a period, bias step), ``Q`` (2x2), ``C`` (3x5), ``D`` (3x1), ``R``
    (3x3), ``P`` (the prior covariance of the Riccati equation) and ``K`` (the filter gain,
    x_post = x_prior + K (y - C x_prior - D u)).
    """
    period = finite_real(period, "period", "s", positive=True, high=MAX_PERIOD_S)
    torque_std = finite_real(torque_std, "torque_std", "N m", positive=True, high=MAX_TORQUE_STD)
    a4, b4 = linearise(params, plant=plant)
    drive = b4
    if motor is not None:  # the voltage drives the torque, the back-EMF damps the wheel
        per_volt = motor.wheel_torque_per_amp / motor.resistance
        speed_row = np.array([[0.0, 1.0 / params.r, 0.0, -1.0]])
        a4 = a4 - per_volt * motor.back_emf_per_wheel_speed * (b4 @ speed_row)
        drive = per_volt * b4
    n = 5
    # zero-order hold of the input and of the torque disturbance at the period: expm of the
    # augmented matrix [[A, B_u, B_w], [0, 0, 0]]
    aug = np.zeros((n + 2, n + 2))
    aug[:4, :4], aug[:4, n : n + 1], aug[:4, n + 1 :] = a4, drive, b4
    phi = expm(aug * period)
    Ad, Bd = phi[:n, :n], phi[:n, n : n + 1]
    G = np.zeros((n, 2))
    G[:, :1] = phi[:n, n + 1 :]
    G[4, 1] = 1.0
    gyro, acc, enc = instruments.gyro, instruments.accelerometer, instruments.encoder
    Q = np.diag([torque_std**2, gyro.bias_walk**2 * period + MIN_VARIANCE])
    h, g = acc.height, params.g
    C = np.zeros((3, n))
    D = np.zeros((3, 1))
    C[0, 3], C[0, 4] = 1.0, 1.0
    C[1, :4] = a4[1] + h * a4[3]
    C[1, 2] -= g
    D[1, 0] = drive[1, 0] + h * drive[3, 0]
    C[2, 0], C[2, 2] = 1.0 / params.r, -1.0
    R = np.diag(
        [
            max(gyro.noise_std**2, MIN_VARIANCE),
            max(acc.noise_std**2, MIN_VARIANCE),
            max(enc.resolution**2 / 12.0, MIN_VARIANCE),
        ]
    )
    P = solve_discrete_are(Ad.T, C.T, G @ Q @ G.T, R)
    K = P @ C.T @ np.linalg.inv(C @ P @ C.T + R)
    return dict(A=Ad, B=Bd, G=G, Q=Q, C=C, D=D, R=R, P=P, K=K)


@dataclass(frozen=True)
class KalmanFilter(Estimator):
    """Steady-state Kalman filter on the linearised model with gyro bias (see the module).

    Parameters
    ----------
    torque_std : float
        Standard deviation of the torque disturbance held over each control period, N m: how
        far the filter trusts its model (larger: it follows the sensors more).
    """

    torque_std: float = 0.1

    def __post_init__(self) -> None:
        object.__setattr__(self, "torque_std", _positive("torque_std", self.torque_std, "N m"))

    def start(self, params, period, instruments, n, motor=None, plant="paper"):
        """The filter of ``n`` members on the model of ``plant``; with ``motor`` its input is
        the driver's voltage."""
        design = kalman_design(params, period, instruments, self.torque_std, motor, plant)
        return _KalmanRun(design, params)


class _KalmanRun:
    def __init__(self, design: dict, params: RobotParams):
        self.d, self.radius = design, params.r
        self.z = None

    def update(self, readings: Readings, command) -> np.ndarray:
        d = self.d
        u = np.asarray(command, dtype=float)[:, None]
        y = np.stack([readings.gyro, readings.accel_forward, readings.wheel_angle], axis=-1)
        if self.z is None:  # first reading: still, at the pitch the accelerometer's model gives
            tilt = (y[:, 1] - u[:, 0] * d["D"][1, 0]) / d["C"][1, 2]
            self.z = np.zeros((len(tilt), 5))
            self.z[:, 2] = tilt
            self.z[:, 0] = self.radius * (readings.wheel_angle + tilt)
            prior = self.z
        else:
            prior = self.z @ d["A"].T + u @ d["B"].T
        innovation = y - prior @ d["C"].T - u @ d["D"].T
        self.z = prior + innovation @ d["K"].T
        return self.z[:, :4].copy()


class EstimatorRun:
    """Instruments and estimator of a batch during a run: :meth:`observe` reads the
    instruments at the true state and returns the estimate the controller sees."""

    def __init__(self, instruments: InstrumentRun, estimator):
        self.instruments, self.estimator = instruments, estimator

    def observe(self, state, xddot, thetaddot, command) -> np.ndarray:
        """The (n, 4) estimate after reading the (n, 4) true ``state`` with its accelerations;
        ``command`` is what the controller applied over the period that ends now: the torque
        (N m), or with a motor the driver's voltage (V)."""
        return self.estimator.update(self.instruments.read(state, xddot, thetaddot), command)


def start_feedback(
    estimator: Estimator,
    instruments: Instruments,
    params: RobotParams,
    period: float,
    n: int,
    n_samples: int,
    motor: MotorModel | None = None,
    plant: str = "paper",
) -> EstimatorRun:
    """Instruments and estimator of ``n`` members for ``n_samples`` control instants, the
    estimator's model (where it has one) that of ``plant``."""
    run = instruments.start(n, n_samples, period, params.r, params.g)
    return EstimatorRun(run, estimator.start(params, period, instruments, n, motor, plant))
