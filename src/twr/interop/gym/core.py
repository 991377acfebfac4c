"""The arithmetic both balancing environments share, vectorised over a batch of robots:
start sampling, one control period of the plant on the C engine, observations, reward and
termination. The environments hold state; these functions do not.

Reward of one control period (the torque ``T`` applied during it, the state ``s`` after it)::

    r = 1 - (theta / fall_angle)^2 - SPEED_WEIGHT (xdot - speed_ref)^2 / (1 m/s)^2
          - TORQUE_WEIGHT (T / torque_limit)^2

so an upright robot at the reference speed with no torque earns 1 per period and a fall ends
the episode (``terminated``) at the latest reward it earned; a state that is no longer finite
ends it with reward -1 and an all-zero observation. Truncation is the time limit of the
registration.
"""

from __future__ import annotations

import math

import numpy as np

from twr.interop.gym.config import BalanceConfig
from twr.params import finite_real, whole_number
from twr.plants.model import STATE_SIZE, THETA, THETADOT, XDOT, X
from twr.sim.c.reaction import rk4_step_of

__all__ = [
    "start_states",
    "actions_of",
    "reset_options",
    "SPEED_WEIGHT",
    "TORQUE_WEIGHT",
    "SENSOR_NAMES",
    "sample_start",
    "advance",
    "observation_bounds",
    "observe",
    "reward",
    "fallen",
]

#: Weight of the squared speed error in the reward, per (m/s)^2.
SPEED_WEIGHT = 0.1
#: Weight of the squared torque, as a fraction of the limit, in the reward.
TORQUE_WEIGHT = 0.01
#: What ``observation="sensor"`` returns: wheel angle (encoder, rad), wheel rate (rad/s),
#: pitch (IMU attitude, rad), pitch rate (gyro, rad/s).
SENSOR_NAMES = ("wheel_angle", "wheel_rate", "pitch", "pitch_rate")
#: Largest travel, wheel speed and pitch rate the observation space admits (m, m/s, rad/s):
#: far beyond what a balancing robot reaches in an episode (50 m/s for 20 s); readings beyond
#: them are clipped like a saturated sensor.
_TRAVEL_RANGE, _SPEED_RANGE, _RATE_RANGE = 1000.0, 50.0, 50.0


#: Most robots in one vector environment (each holds its state and ``delay`` pending
#: torques: 1e5 robots with the largest delay of 1000 periods take 0.8 GB).
MAX_NUM_ENVS = 100_000


def start_states(value, n: int) -> np.ndarray:
    """Start states given in ``reset`` options as an (n, 4) array; a one-line error names the
    expected shape and units otherwise."""
    n = whole_number(n, "n", low=1, high=MAX_NUM_ENVS)
    try:
        states = np.asarray(value, dtype=float).reshape(n, STATE_SIZE)
    except (TypeError, ValueError):
        states = np.full((n, STATE_SIZE), np.nan)
    if not np.all(np.isfinite(states)):
        raise ValueError(
            f"reset options: the start must be {n} x 4 finite numbers (m, m/s, rad, rad/s); "
            f"got {value!r}"
        )
    return states


def sample_start(config: BalanceConfig, rng: np.random.Generator, n: int) -> np.ndarray:
    """``n`` start states drawn uniformly from the configured box, shape (n, 4)."""
    center = np.asarray(config.start_center)
    half = np.asarray(config.start_halfwidth)
    return center + half * rng.uniform(-1.0, 1.0, size=(n, STATE_SIZE))


def advance(config: BalanceConfig, states: np.ndarray, torques: np.ndarray) -> np.ndarray:
    """The states one control period later under torques held over it (N m), by
    ``hold_steps`` RK4 steps of libtwr's step of the plant (``twr.sim.c.binding.rk4_step``, or
    ``twr.sim.c.reaction.reaction_rk4_step``)."""
    step = rk4_step_of(config.plant, "the Gym environment")
    x = np.asarray(states, dtype=float)
    for _ in range(config.hold_steps):
        x = step(config.params, x, torques, config.dt)
    return x


def actions_of(action, n: int, limit: float) -> np.ndarray:
    """The (n,) torques of an ``action`` of n numbers (shape (n,), (n, 1), or a number when
    n is 1), clipped to the limit (N m); a wrong shape or a non-finite torque is a one-line
    error, not a guess."""
    n = whole_number(n, "n", low=1)
    limit = finite_real(limit, "limit", "N m", positive=True)
    value = np.asarray(action)
    shapes = ((n,), (n, 1)) + (((), (1, 1)) if n == 1 else ())
    ok = value.shape in shapes and value.dtype.kind in "iuf"
    torques = value.astype(float).reshape(n) if ok else None
    if torques is None or not np.all(np.isfinite(torques)):
        raise ValueError(
            f"action must be {n} finite torque{'s' if n > 1 else ''} (N m), shape ({n},) or "
            f"({n}, 1); got {action!r}"
        )
    return np.clip(torques, -limit, limit)


def reset_options(options, allowed: str) -> dict:
    """The ``reset`` options, after refusing keys other than ``allowed``."""
    options = dict(options or {})
    unknown = sorted(set(options) - {allowed})
    if unknown:
        raise ValueError(f"reset options: unknown keys {unknown}; allowed [{allowed!r}]")
    return options


def observation_bounds(config: BalanceConfig) -> tuple[np.ndarray, np.ndarray]:
    """(low, high) of one observation (units of ``observe``)."""
    if config.observation == "state":
        high = np.array([_TRAVEL_RANGE, _SPEED_RANGE, math.pi, _RATE_RANGE])
    else:
        r = config.params.r
        high = np.array([_TRAVEL_RANGE / r, _SPEED_RANGE / r, math.pi, _RATE_RANGE])
    return -high, high


def observe(config: BalanceConfig, states: np.ndarray, noise: np.ndarray) -> np.ndarray:
    """What the agent sees of the states (plus measurement noise in state units), clipped
    to :func:`observation_bounds`: the state itself, or the sensor readings of
    :data:`SENSOR_NAMES`."""
    seen = np.asarray(states, dtype=float) + noise
    if config.observation == "sensor":
        r = config.params.r
        seen = np.stack(
            [seen[:, X] / r, seen[:, XDOT] / r, seen[:, THETA], seen[:, THETADOT]], axis=-1
        )
    low, high = observation_bounds(config)
    return np.clip(seen, low, high)


def reward(config: BalanceConfig, states: np.ndarray, torques: np.ndarray) -> np.ndarray:
    """Reward of each robot for the period that ended in ``states`` (see the module)."""
    theta = states[:, THETA] / config.fall_angle
    speed = states[:, XDOT] - config.speed_ref
    effort = np.asarray(torques) / config.torque_limit
    return 1.0 - theta**2 - SPEED_WEIGHT * speed**2 - TORQUE_WEIGHT * effort**2


def fallen(config: BalanceConfig, states: np.ndarray) -> np.ndarray:
    """Whether each robot has fallen (|theta| >= fall_angle) or left the finite numbers."""
    return (np.abs(states[:, THETA]) >= config.fall_angle) | ~np.all(np.isfinite(states), axis=1)
