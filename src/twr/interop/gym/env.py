"""``twr/Balance-v0``: keep a two-wheeled robot upright (and at a speed reference) with the
wheel torque.

==============  ==========================================================================
observation     ``"state"``: (x m, xdot m/s, theta rad, thetadot rad/s); ``"sensor"``:
                (wheel angle rad, wheel rate rad/s, pitch rad, pitch rate rad/s); with the
                configured noise, clipped to the bounds of the space
action          wheel torque (N m, shape (1,)) in [-torque_limit, torque_limit]; applied
                ``delay`` control periods later and held for one period
reward          :mod:`twr.interop.gym.core` (1 per period upright at the reference, less squared
                pitch, speed error and torque)
terminated      |theta| >= fall_angle, or a non-finite state (reward -1)
truncated       by the time limit of the registration (1000 periods, 10 s at 100 Hz)
==============  ==========================================================================

Options (keywords of ``gymnasium.make``) are those of :func:`twr.interop.gym.config.make_config`.
"""

from __future__ import annotations

from collections import deque

import gymnasium
import numpy as np
from gymnasium import spaces

from twr.figures.drawing import render_rgb
from twr.interop.gym.config import BalanceConfig, make_config
from twr.interop.gym.core import (
    actions_of,
    advance,
    fallen,
    observation_bounds,
    observe,
    reset_options,
    reward,
    sample_start,
    start_states,
)

__all__ = ["BalanceEnv", "spaces_of"]


def spaces_of(config: BalanceConfig) -> tuple[spaces.Box, spaces.Box]:
    """(observation space, action space) of one robot."""
    low, high = observation_bounds(config)
    limit = config.torque_limit
    return (
        spaces.Box(low, high, dtype=np.float64),
        spaces.Box(-limit, limit, shape=(1,), dtype=np.float64),
    )


class BalanceEnv(gymnasium.Env):
    """One robot; see the module for the spaces, reward and termination.

    Parameters
    ----------
    render_mode : {None, "rgb_array"}
        ``"rgb_array"``: :meth:`render` returns the robot drawn to scale (uint8, H x W x 3).
    **options
        :func:`twr.interop.gym.config.make_config` keywords (plant, robot, observation, start,
        speed_ref, noise, delay, control_rate, dt, torque_limit, fall_angle).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 50}

    def __init__(self, render_mode: str | None = None, **options) -> None:
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be None or 'rgb_array'; got {render_mode!r}")
        self.config = make_config(**options)
        self.render_mode = render_mode
        self.observation_space, self.action_space = spaces_of(self.config)
        self._state = np.zeros((1, 4))
        self._torque = 0.0
        self._pending: deque[float] = deque()

    @property
    def state(self) -> np.ndarray:
        """The true state (m, m/s, rad, rad/s), a copy."""
        return self._state[0].copy()

    def _observation(self) -> np.ndarray:
        cfg = self.config
        noise = self.np_random.standard_normal((1, 4)) * np.asarray(cfg.noise_std)
        return observe(cfg, self._state, noise)[0]

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """Start a new episode: ``options={"state": 4 numbers}`` starts from that state,
        otherwise from the start distribution. Returns (observation, info)."""
        super().reset(seed=seed)
        options = reset_options(options, "state")
        if "state" in options:
            start = start_states(options["state"], 1)
        else:
            start = sample_start(self.config, self.np_random, 1)
        self._state = start
        self._torque = 0.0
        self._pending = deque([0.0] * self.config.delay)
        return self._observation(), {"state": self.state}

    def step(self, action):
        """Apply the torque ``action`` (N m; clipped to the limit) for one control period."""
        cfg = self.config
        limit = cfg.torque_limit
        torque = float(actions_of(action, 1, limit)[0])
        self._pending.append(torque)
        self._torque = self._pending.popleft()
        self._state = advance(cfg, self._state, np.array([self._torque]))
        done = bool(fallen(cfg, self._state)[0])
        if done and not np.all(np.isfinite(self._state)):
            obs = np.zeros(self.observation_space.shape)
            value = -1.0
        else:
            obs = self._observation()
            value = float(reward(cfg, self._state, np.array([self._torque]))[0])
        return obs, value, done, False, {"state": self.state, "torque": self._torque}

    def render(self):
        """The robot drawn to scale (``render_mode="rgb_array"``), else None."""
        if self.render_mode != "rgb_array":
            return None
        return render_rgb(self.config.params, self._state[0], self._torque)
