"""The closed loop as data: :class:`LoopSpec` (what to simulate) and the simulation statuses.

A :class:`LoopSpec` holds everything an engine needs besides the initial states: plant
parameters and plant model, controller, speed reference, torque limit, sampling, feedback
path, fall angle and the integration grid. It is validated once, on construction, so every
engine of :mod:`twr.sim.engines` reads plain, checked fields. The map from the controller's
:class:`~twr.controllers.base.ControlStatus` to the :class:`SimStatus` of a member is
:func:`sim_status`, here and nowhere else.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import IntEnum
from typing import NamedTuple

import numpy as np

from twr.controllers.base import Controller, ControlStatus
from twr.hardware.estimators import Estimator
from twr.hardware.instruments import Instruments
from twr.hardware.motor import MotorModel
from twr.hardware.sensing import SensorModel
from twr.params import RobotParams, finite_real, real_array, real_values, whole_number
from twr.plants import Plant, get_plant
from twr.plants.impulse import Push, apply_push
from twr.plants.model import THETA
from twr.plants.slope import check_slope, on_slope

__all__ = [
    "SimStatus",
    "STATUS_MESSAGES",
    "sim_status",
    "LoopSpec",
    "EngineResult",
    "saturate",
    "terminal_status",
    "positive_number",
    "number_in_range",
    "checked_grid",
    "checked_record_every",
    "checked_multiple",
    "StepGrid",
]


class SimStatus(IntEnum):
    """How a simulated member ended (same codes as the C library)."""

    COMPLETED = 0
    FELL = 1
    SINGULAR = 2
    NONFINITE = 3
    NUMERICAL = 4


STATUS_MESSAGES = {
    SimStatus.COMPLETED: "completed: reached t_final",
    SimStatus.FELL: "fell: |theta| reached the fall angle",
    SimStatus.SINGULAR: "singular: the control law reached its singularity guard",
    SimStatus.NONFINITE: "non-finite: state or torque became NaN or infinite",
    SimStatus.NUMERICAL: "numerical: the integration was unstable at this step (not a fall)",
}

# Index: ControlStatus code; value: the SimStatus of a member whose law reports it.
_SIM_OF_CONTROL = np.zeros(max(ControlStatus) + 1, dtype=np.int8)
_SIM_OF_CONTROL[ControlStatus.OK] = SimStatus.COMPLETED
_SIM_OF_CONTROL[ControlStatus.SINGULAR] = SimStatus.SINGULAR
_SIM_OF_CONTROL[ControlStatus.NONFINITE] = SimStatus.NONFINITE


def sim_status(control_status):
    """The :class:`SimStatus` code(s) of members whose law returned ``control_status``
    (OK -> COMPLETED, i.e. still running; SINGULAR -> SINGULAR; NONFINITE -> NONFINITE)."""
    codes = np.asarray(real_values(control_status, "control_status"))
    if codes.dtype.kind not in "iu" or np.any((codes < 0) | (codes >= len(_SIM_OF_CONTROL))):
        raise ValueError(
            f"control_status must be ControlStatus codes in [0, {len(_SIM_OF_CONTROL) - 1}]; "
            f"got {control_status!r}"
        )
    codes = _SIM_OF_CONTROL[np.asarray(control_status, dtype=np.intp)]
    return int(codes) if codes.ndim == 0 else codes


#: Most integration steps of one run (t_final / dt): beyond it a run takes days.
MAX_STEPS = 10**12


def positive_number(name: str, value, unit: str) -> float:
    """``value`` as a float when it is a finite number > 0 (True is not 1, "1" is not 1);
    otherwise a ``ValueError`` naming ``name`` and its ``unit``."""
    return finite_real(value, name, unit, positive=True)


#: Tolerances of the adaptive reference (DOP853): rtol in [RTOL_RANGE] (below about 100
#: machine epsilons scipy raises it itself; 0 or NaN never finish), atol in [ATOL_RANGE].
RTOL_RANGE = (1e-13, 0.1)
#: Most threads a batch is split over (libtwr's TWR_MAX_THREADS).
MAX_THREADS = 64
ATOL_RANGE = (0.0, 1.0)


def number_in_range(name: str, value, low: float, high: float) -> float:
    """``value`` as a float when it is a finite number in [low, high]; otherwise a
    ``ValueError`` naming ``name`` and the range."""
    return finite_real(value, name, low=low, high=high)


def checked_grid(t_final, dt) -> tuple[float, float]:
    """(t_final, dt) in s: finite numbers > 0, dt at most t_final, t_final a whole multiple of
    dt and at most :data:`MAX_STEPS` steps; otherwise a ``ValueError`` naming the field."""
    t_final = positive_number("t_final", t_final, "s")
    dt = positive_number("dt", dt, "s")
    if dt > t_final:
        raise ValueError(f"dt must be at most t_final = {t_final} s; got {dt}")
    steps = t_final / dt
    if not steps <= MAX_STEPS:
        raise ValueError(
            f"dt = {dt:g} s makes t_final / dt = {steps:.3g} steps, more than "
            f"{MAX_STEPS:.0e}: give a larger dt or a shorter t_final"
        )
    if not math.isclose(round(steps) * dt, t_final, rel_tol=1e-9):
        raise ValueError(
            f"t_final must be a whole multiple of dt = {dt:g} s (it would end at "
            f"{round(steps) * dt:.6g} s); got {t_final:g}"
        )
    return t_final, dt


def checked_record_every(every) -> int:
    """``every`` when it is an integer >= 1; otherwise a ``ValueError`` naming record_every."""
    return whole_number(every, "record_every", low=1)


def checked_multiple(name: str, period: float, dt: float) -> int:
    """The steps of dt (s) in ``period`` (s) when it is a positive multiple of it; otherwise a
    ``ValueError`` naming ``name``."""
    hold = int(round(period / dt))
    if hold < 1 or not math.isclose(hold * dt, period, rel_tol=1e-9):
        raise ValueError(f"{name} must be a positive multiple of dt = {dt} s; got {period}")
    return hold


class StepGrid:
    """The integration grid of a loop with ``t_final`` and ``dt`` (s) and ``record_every``."""

    @property
    def n_steps(self) -> int:
        """Integration steps from 0 to ``t_final``."""
        return int(round(self.t_final / self.dt))

    @property
    def n_records(self) -> int:
        """Samples of the output (the initial one included)."""
        return self.n_steps // self.record_every + 1

    @property
    def record_times(self) -> np.ndarray:
        """Times of the output samples, s."""
        return np.arange(self.n_records) * (self.dt * self.record_every)


@dataclass(frozen=True)
class LoopSpec(StepGrid):
    """One closed loop to simulate, validated on construction (SI units).

    Parameters
    ----------
    params : RobotParams
        The robot simulated (it may differ from the robot the controller was designed
        for; :class:`twr.sim.batching.RobotBatch` gives one robot per member).
    controller : Controller
        Any controller of :mod:`twr.controllers`.
    t_final : float
        Horizon, s.
    dt : float
        RK4 step and output sampling interval (times ``record_every``), s.
    plant : Plant or str
        Plant model (:class:`twr.plants.Plant`) or its name in :data:`twr.plants.PLANTS`;
        the spec holds the object.
    speed_ref : float
        Desired forward speed, m/s.
    torque_limit : float or None
        Symmetric wheel-torque limit, N m; None for unlimited.
    control_period : float or None
        Period of a sampled controller with zero-order hold, s, a multiple of ``dt``; None
        evaluates the law at every RK4 stage.
    sensor : SensorModel or None
        Noise and delay of the feedback path; needs ``control_period``.
    record_every : int
        Keep every ``record_every``-th step in the output.
    fall_angle : float
        |theta| at which the robot has fallen, rad.
    rtol, atol : float
        Tolerances of the adaptive reference integrator (relative; state units).
    threads : int
        Threads of the C engine (results do not depend on it).
    motor : MotorModel or None
        The wheels' DC motors and driver (:mod:`twr.hardware.motor`): the law's torque (after
        ``torque_limit``) is a request the driver turns into a voltage; None applies it as is.
    instruments : Instruments or None
        Gyro, accelerometer and encoders (:mod:`twr.hardware.instruments`) read at each control
        instant; needs ``control_period`` and an ``estimator``.
    estimator : Estimator or None
        Turns the readings into the state the controller sees (:mod:`twr.hardware.estimators`).
    slope : float
        Inclination of the floor, rad (+ rising forward), within
        :data:`twr.plants.slope.MAX_SLOPE_DEG`: the spec's plant becomes that plant on the
        slope (:func:`twr.plants.slope.on_slope`; the numpy and DOP853 engines run it).
    push : Push or None
        A horizontal impulse on the body (:class:`twr.plants.impulse.Push`) at a time that is
        a multiple of ``dt`` before ``t_final``: the velocities jump at that step (the numpy
        and DOP853 engines).
    """

    params: RobotParams
    controller: Controller
    t_final: float
    dt: float = 1e-3
    plant: Plant | str = "paper"
    speed_ref: float = 0.0
    torque_limit: float | None = None
    control_period: float | None = None
    sensor: SensorModel | None = None
    record_every: int = 1
    fall_angle: float = math.pi / 2
    rtol: float = 1e-10
    atol: float = 1e-12
    threads: int = 1
    motor: MotorModel | None = None
    instruments: Instruments | None = None
    estimator: Estimator | None = None
    slope: float = 0.0
    push: Push | None = None

    def __post_init__(self) -> None:
        def put(name, value):
            object.__setattr__(self, name, value)

        t_final, dt = checked_grid(self.t_final, self.dt)
        put("t_final", t_final)
        put("dt", dt)
        put("plant", get_plant(self.plant))
        if self.torque_limit is not None:
            put("torque_limit", positive_number("torque_limit", self.torque_limit, "N m"))
        put("speed_ref", finite_real(self.speed_ref, "speed_ref", "(m/s)"))
        every = checked_record_every(self.record_every)
        steps = self.n_steps
        if every > steps:
            raise ValueError(
                f"record_every must be at most the {steps} steps of t_final / dt; got {every}"
            )
        put("fall_angle", positive_number("fall_angle", self.fall_angle, "rad"))
        whole_number(self.threads, "threads", low=1, high=MAX_THREADS)
        put("rtol", number_in_range("rtol", self.rtol, *RTOL_RANGE))
        put("atol", number_in_range("atol", self.atol, *ATOL_RANGE))
        if self.control_period is not None:
            period = positive_number("control_period", self.control_period, "s")
            if period > self.t_final:
                raise ValueError(
                    f"control_period must be at most t_final = {self.t_final:g} s; got {period:g}"
                )
            checked_multiple("control_period", period, self.dt)
            put("control_period", period)
        if self.sensor is not None and self.control_period is None:
            raise ValueError("sensor needs a sampled controller: give control_period (s)")
        if self.sensor is not None and not isinstance(self.sensor, SensorModel):
            raise ValueError(
                f"sensor must be a twr.hardware.sensing.SensorModel; got {self.sensor!r}"
            )
        if self.motor is not None and not isinstance(self.motor, MotorModel):
            raise ValueError(f"motor must be a twr.hardware.motor.MotorModel; got {self.motor!r}")
        if self.motor is not None:
            self.motor.check_robot(self.params)
        self._check_feedback()
        self._check_disturbances()

    def _check_disturbances(self) -> None:
        slope = check_slope(self.slope)
        object.__setattr__(self, "slope", slope)
        if slope != 0.0:
            if self.instruments is not None:
                raise ValueError(
                    "slope with instruments is not modelled (the accelerometer and the Kalman "
                    "design assume a flat floor): give slope = 0 or no instruments"
                )
            object.__setattr__(self, "plant", on_slope(self.plant, slope))
        push = self.push
        if push is None:
            return
        if not isinstance(push, Push):
            raise ValueError(f"push must be a twr.plants.impulse.Push; got {push!r}")
        self.plant.require("body_reaction", "a push")
        if not isinstance(self.params, RobotParams):
            raise ValueError("a push needs one robot (RobotParams), not a batch of plants")
        step = round(push.time / self.dt)
        if push.time >= self.t_final or not math.isclose(step * self.dt, push.time, abs_tol=1e-12):
            raise ValueError(
                f"push time must be a multiple of dt = {self.dt:g} s in [0, t_final = "
                f"{self.t_final:g} s); got {push.time:g}"
            )

    @property
    def push_step(self) -> int | None:
        """The integration step at whose start the push strikes (None without one)."""
        return None if self.push is None else int(round(self.push.time / self.dt))

    def pushed(self, state: np.ndarray) -> np.ndarray:
        """The states (..., 4) just after the spec's push."""
        return apply_push(self.params, state, self.push, self.plant.slope)

    def _check_feedback(self) -> None:
        instruments, estimator = self.instruments, self.estimator
        if instruments is None and estimator is None:
            return
        if instruments is not None and not isinstance(instruments, Instruments):
            raise ValueError(
                f"instruments must be a twr.hardware.instruments.Instruments; got {instruments!r}"
            )
        if estimator is not None and not isinstance(estimator, Estimator):
            raise ValueError(
                f"estimator must be a twr.hardware.estimators.Estimator; got {estimator!r}"
            )
        if instruments is None or estimator is None:
            raise ValueError("instruments and estimator go together: give both (or neither)")
        if self.control_period is None:
            raise ValueError("instruments need a sampled controller: give control_period (s)")
        if self.sensor is not None and any(self.sensor.noise_std):
            raise ValueError(
                "sensor noise_std adds noise to the state, instruments have their own: give "
                "SensorModel(delay_periods=...) only"
            )
        if not isinstance(self.params, RobotParams):
            raise ValueError("an estimator needs one robot (RobotParams), not a batch of plants")

    @property
    def hold_steps(self) -> int | None:
        """Integration steps per control period (None for a continuous law)."""
        if self.control_period is None:
            return None
        return int(round(self.control_period / self.dt))

    def saturate(self, torque):
        """(applied torque N m, whether the limit was active) for the law's torque."""
        return saturate(torque, self.torque_limit)


class EngineResult(NamedTuple):
    """What an engine returns for a batch of N members and K samples."""

    #: Sample times (K,), s.
    t: np.ndarray
    #: Physical states (N, K, 4); NaN after a member's end.
    states: np.ndarray
    #: Applied torques (N, K), N m.
    torques: np.ndarray
    #: Whether the torque limit was active (N, K).
    saturated: np.ndarray
    #: :class:`SimStatus` code of each member (N,).
    status: np.ndarray
    #: Time of each member's last valid sample (N,), s.
    end_time: np.ndarray
    #: Metrics accumulated at every step (:data:`twr.sim.stepmetrics.FIELDS` -> (N,) arrays).
    metrics: dict | None = None


def saturate(torque, torque_limit: float | None):
    """Clip ``torque`` (N m) to +-``torque_limit``; also return where the limit was active."""
    real_values(torque, "torque")
    if torque_limit is not None:
        torque_limit = positive_number("torque_limit", torque_limit, "N m")
    if torque_limit is None:
        return torque, np.zeros(np.shape(torque), dtype=bool)
    return np.clip(torque, -torque_limit, torque_limit), np.abs(torque) > torque_limit


def terminal_status(state, fall_angle: float):
    """Status code of each member of a (N, 4) batch of states (COMPLETED: still running)."""
    state = real_array(state, "state", last=4, finite=False)
    fall_angle = positive_number("fall_angle", fall_angle, "rad")
    status = np.full(state.shape[0], SimStatus.COMPLETED, dtype=np.int8)
    status[np.abs(state[:, THETA]) >= fall_angle] = SimStatus.FELL
    status[~np.all(np.isfinite(state), axis=1)] = SimStatus.NONFINITE
    return status
