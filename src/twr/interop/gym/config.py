"""Options of the balancing environments, validated once and shared by the single and the
vector environment.

Everything is SI: angles in rad, rates in rad/s, torques in N m, periods in s. An option out
of range raises ``ValueError`` naming it and its allowed range.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from twr.params import RobotParams, preset
from twr.plants.model import STATE_SIZE, STATE_UNITS, holding_torque
from twr.robot import load_robot

__all__ = [
    "PLANTS",
    "OBSERVATIONS",
    "DEFAULT_START",
    "TORQUE_LIMIT_TILT",
    "MAX_CONTROL_RATE",
    "MAX_HOLD_STEPS",
    "MAX_DT",
    "BalanceConfig",
    "make_config",
]

#: Plants the environment can simulate ("paper": the planar model of eqs. 1-2; "reaction":
#: the motors push back on the body, docs/reaction-plant.md).
PLANTS = ("paper", "reaction")
#: Largest control rate, Hz, RK4 step, s, and RK4 steps in one control period: one ``step``
#: of the environment is bounded work (a control rate of 1e-9 Hz was 5e11 RK4 steps).
MAX_CONTROL_RATE = 1e6
MAX_DT = 1.0
MAX_HOLD_STEPS = 100_000
#: Largest |speed reference|, m/s (the command line's range; the reward squares it).
MAX_SPEED_REF = 50.0
#: Observation kinds: the true state, or what a robot's sensors read (see ``observe``).
OBSERVATIONS = ("state", "sensor")
#: Uniform start distribution: half-widths of each state component around the upright (m,
#: m/s, rad, rad/s); 10 degrees of pitch and 0.1 rad/s of pitch rate.
DEFAULT_START = (0.0, 0.0, math.radians(10.0), 0.1)
#: The default torque limit is the torque that holds the body still at this tilt, rad: the
#: largest steady lean the motors can support (``twr.plants.model.holding_torque``).
TORQUE_LIMIT_TILT = math.radians(60.0)


def _positive(name: str, value, unit: str, high: float = math.inf) -> float:
    number = math.nan
    if isinstance(value, int | float | np.integer | np.floating) and not isinstance(value, bool):
        number = float(value)
    if not (math.isfinite(number) and 0 < number <= high):
        allowed = f"> 0 {unit}" if high == math.inf else f"in (0, {high:g}] {unit}"
        raise ValueError(f"{name} must be a finite number {allowed}; got {value!r}")
    return number


def _four(name: str, value, *, low: float = 0.0) -> tuple[float, ...]:
    try:
        values = tuple(float(v) for v in np.asarray(value, dtype=float).reshape(-1))
    except (TypeError, ValueError):
        values = ()
    if len(values) != STATE_SIZE or not all(math.isfinite(v) and v >= low for v in values):
        raise ValueError(
            f"{name} must be 4 finite numbers >= {low:g} ({', '.join(STATE_UNITS)}); got {value!r}"
        )
    return values


@dataclass(frozen=True)
class BalanceConfig:
    """Validated options of ``twr/Balance-v0`` (build it with :func:`make_config`).

    Attributes
    ----------
    params : RobotParams
        The simulated robot.
    observation : {"state", "sensor"}
        What the agent sees.
    start_center, start_halfwidth : tuple of 4 floats
        Start states are uniform in center +- halfwidth (m, m/s, rad, rad/s).
    speed_ref : float
        Speed reference of the reward, m/s.
    noise_std : tuple of 4 floats
        Gaussian noise on each state component before it is observed (state units).
    delay : int
        Control periods between an action and the torque reaching the wheels (>= 0).
    control_period : float
        Time between two actions, s; the torque is held over it (zero-order hold).
    dt : float
        RK4 step of the plant, s; ``control_period`` is a whole number of steps.
    torque_limit : float
        Largest |torque| the motors give, N m (the bound of the action space).
    fall_angle : float
        |theta| that ends an episode (terminated), rad.
    """

    params: RobotParams
    observation: str = "state"
    start_center: tuple[float, ...] = (0.0, 0.0, 0.0, 0.0)
    start_halfwidth: tuple[float, ...] = DEFAULT_START
    speed_ref: float = 0.0
    noise_std: tuple[float, ...] = (0.0, 0.0, 0.0, 0.0)
    delay: int = 0
    control_period: float = 0.01
    dt: float = 0.002
    torque_limit: float = 0.0
    fall_angle: float = math.pi / 2
    plant: str = field(default="paper")

    @property
    def hold_steps(self) -> int:
        """RK4 steps per control period."""
        return int(round(self.control_period / self.dt))


def make_config(
    *,
    plant: str | None = None,
    robot: str | Path | RobotParams | None = None,
    observation: str = "state",
    start: dict | None = None,
    speed_ref: float = 0.0,
    noise: tuple[float, float, float, float] | None = None,
    delay: int = 0,
    control_rate: float = 100.0,
    dt: float = 0.002,
    torque_limit: float | None = None,
    fall_angle: float = math.pi / 2,
) -> BalanceConfig:
    """Check the environment options and return a :class:`BalanceConfig`.

    Parameters
    ----------
    plant : {"paper", "reaction"}, optional
        The plant model; default the robot file's ``plant`` key (``twr.plants``), else
        "paper".
    robot : path, RobotParams or None
        A robot TOML file (keys of :class:`~twr.params.RobotParams`), parameters, or None for
        the paper's Table I.
    observation : {"state", "sensor"}
    start : dict, optional
        ``{"center": 4 numbers, "halfwidth": 4 numbers}`` of the uniform start distribution
        (m, m/s, rad, rad/s); default upright +- (0, 0, 10 deg, 0.1 rad/s).
    speed_ref : float
        m/s.
    noise : 4 numbers, optional
        Measurement noise standard deviations (m, m/s, rad, rad/s).
    delay : int
        Transport delay of the action, control periods.
    control_rate : float
        Actions per second, Hz, in (0, :data:`MAX_CONTROL_RATE`] (control period
        1/control_rate, a multiple of ``dt`` of at most :data:`MAX_HOLD_STEPS` steps).
    dt : float
        Plant RK4 step, s, in (0, :data:`MAX_DT`].
    torque_limit : float, optional
        N m; default the holding torque at :data:`TORQUE_LIMIT_TILT`.
    fall_angle : float
        rad, in (0, pi/2].
    """
    if robot is None:
        params = preset("paper")
    elif isinstance(robot, RobotParams):
        params = robot
    else:
        loaded = load_robot(robot)  # read and validated once
        params = loaded.params
        plant = loaded.plant.name if plant is None else plant
    plant = "paper" if plant is None else plant
    if plant not in PLANTS:
        raise ValueError(f"plant must be one of {PLANTS}; got {plant!r}")
    if observation not in OBSERVATIONS:
        raise ValueError(f"observation must be one of {OBSERVATIONS}; got {observation!r}")
    start = dict(start or {})
    unknown = sorted(set(start) - {"center", "halfwidth"})
    if unknown:
        raise ValueError(f"start: unknown keys {unknown}; allowed ['center', 'halfwidth']")
    center = _four("start center", start.get("center", (0.0,) * 4), low=-math.inf)
    halfwidth = _four("start halfwidth", start.get("halfwidth", DEFAULT_START))
    real = isinstance(speed_ref, int | float | np.integer | np.floating)
    if not (real and not isinstance(speed_ref, bool) and abs(speed_ref) <= MAX_SPEED_REF):
        raise ValueError(
            f"speed_ref must be a number in [-{MAX_SPEED_REF:g}, {MAX_SPEED_REF:g}] m/s; got "
            f"{speed_ref!r}"
        )
    noise_std = _four("noise", noise if noise is not None else (0.0,) * 4)
    integer = isinstance(delay, int | np.integer) and not isinstance(delay, bool)
    if not (integer and 0 <= delay <= 1000):
        raise ValueError(f"delay must be an integer in [0, 1000] control periods; got {delay!r}")
    rate = _positive("control_rate", control_rate, "Hz", MAX_CONTROL_RATE)
    dt = _positive("dt", dt, "s", MAX_DT)
    period = 1.0 / rate
    if not period / dt <= MAX_HOLD_STEPS:
        raise ValueError(
            f"control_rate and dt must give at most {MAX_HOLD_STEPS} RK4 steps per control "
            f"period; got 1/{control_rate} Hz / {dt} s = {period / dt:.3g}"
        )
    steps = int(round(period / dt))
    if steps < 1 or not math.isclose(steps * dt, period, rel_tol=1e-9):
        raise ValueError(
            f"control_rate must make 1/control_rate a whole multiple of dt = {dt} s; "
            f"got {control_rate} Hz"
        )
    fall = _positive("fall_angle", fall_angle, "rad")
    if fall > math.pi / 2:
        raise ValueError(f"fall_angle must be in (0, pi/2] rad; got {fall_angle!r}")
    if abs(center[2]) + halfwidth[2] >= fall:
        raise ValueError("start: |pitch center| + halfwidth must be below fall_angle (rad)")
    if torque_limit is None:
        limit = float(holding_torque(params, TORQUE_LIMIT_TILT))
    else:
        limit = _positive("torque_limit", torque_limit, "N m")
    return BalanceConfig(
        params=params,
        observation=observation,
        start_center=center,
        start_halfwidth=halfwidth,
        speed_ref=float(speed_ref),
        noise_std=noise_std,
        delay=int(delay),
        control_period=period,
        dt=dt,
        torque_limit=limit,
        fall_angle=fall,
        plant=plant,
    )
