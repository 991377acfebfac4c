"""A batch of ``twr/Balance-v0`` robots stepped together through the C engine.

The vector environment keeps every robot's state in one (N, 4) array and advances all of
them per control period with ``twr.sim.c.binding.rk4_step``, the step of the single environment, so
robot i of the batch follows the same trajectory as a single environment given the same
actions. It resets a finished robot on the step after its episode ended (Gymnasium's
``NEXT_STEP`` autoreset: that step returns its reset observation, reward 0, and ignores its
action) and truncates episodes at ``max_episode_steps`` control periods.
"""

from __future__ import annotations

import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from twr.figures.drawing import render_rgb
from twr.interop.gym.config import make_config
from twr.interop.gym.core import (
    MAX_NUM_ENVS,
    actions_of,
    advance,
    fallen,
    observe,
    reset_options,
    reward,
    sample_start,
    start_states,
)
from twr.interop.gym.env import spaces_of

__all__ = ["BalanceVectorEnv", "MAX_EPISODE_STEPS", "MAX_NUM_ENVS"]

#: Episode length of the registration, control periods (10 s at the default 100 Hz).
MAX_EPISODE_STEPS = 1000


class BalanceVectorEnv(VectorEnv):
    """``num_envs`` robots of the same configuration (see :mod:`twr.interop.gym.env`).

    Parameters
    ----------
    num_envs : int
        Robots in the batch, in [1, :data:`MAX_NUM_ENVS`].
    max_episode_steps : int
        Control periods after which an episode is truncated.
    render_mode : {None, "rgb_array"}
        ``"rgb_array"``: :meth:`render` returns one frame per robot.
    **options
        :func:`twr.interop.gym.config.make_config` keywords.
    """

    metadata = {
        "render_modes": ["rgb_array"],
        "render_fps": 50,
        "autoreset_mode": AutoresetMode.NEXT_STEP,
    }

    def __init__(
        self,
        num_envs: int = 1,
        *,
        max_episode_steps: int = MAX_EPISODE_STEPS,
        render_mode: str | None = None,
        **options,
    ) -> None:
        integer = (int, np.integer)
        if not (
            isinstance(num_envs, integer)
            and not isinstance(num_envs, bool)
            and 1 <= num_envs <= MAX_NUM_ENVS
        ):
            raise ValueError(
                f"num_envs must be an integer in [1, {MAX_NUM_ENVS}]; got {num_envs!r}"
            )
        if not (
            isinstance(max_episode_steps, integer)
            and not isinstance(max_episode_steps, bool)
            and max_episode_steps >= 1
        ):
            raise ValueError(
                f"max_episode_steps must be an integer >= 1; got {max_episode_steps!r}"
            )
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be None or 'rgb_array'; got {render_mode!r}")
        self.config = make_config(**options)
        self.num_envs = int(num_envs)
        self.max_episode_steps = int(max_episode_steps)
        self.render_mode = render_mode
        self.single_observation_space, self.single_action_space = spaces_of(self.config)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        n = self.num_envs
        self._states = np.zeros((n, 4))
        self._torques = np.zeros(n)
        self._pending = np.zeros((n, self.config.delay))
        self._steps = np.zeros(n, dtype=np.int64)
        self._autoreset = np.zeros(n, dtype=bool)

    @property
    def states(self) -> np.ndarray:
        """True states of the batch, (N, 4) in m, m/s, rad, rad/s (a copy)."""
        return self._states.copy()

    def _observe(self) -> np.ndarray:
        cfg = self.config
        noise = self.np_random.standard_normal(self._states.shape) * np.asarray(cfg.noise_std)
        return observe(cfg, np.nan_to_num(self._states), noise)

    def _restart(self, mask: np.ndarray, starts: np.ndarray | None = None) -> None:
        k = int(mask.sum())
        if starts is None:
            starts = sample_start(self.config, self.np_random, k)
        self._states[mask] = starts
        self._torques[mask] = 0.0
        self._pending[mask] = 0.0
        self._steps[mask] = 0

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """Reset every robot; ``options={"states": (N, 4)}`` gives the start states.
        Returns (observations (N, obs), info)."""
        super().reset(seed=seed)
        options = reset_options(options, "states")
        starts = None
        if "states" in options:
            starts = start_states(options["states"], self.num_envs)
        self._restart(np.ones(self.num_envs, dtype=bool), starts)
        self._autoreset[:] = False
        return self._observe(), {"state": self.states}

    def step(self, actions):
        """One control period for every robot; actions are torques (N m), shape (N, 1)."""
        cfg = self.config
        limit = cfg.torque_limit
        actions = actions_of(actions, self.num_envs, limit)
        if cfg.delay:
            applied = self._pending[:, 0].copy()
            self._pending = np.concatenate([self._pending[:, 1:], actions[:, None]], axis=1)
        else:
            applied = actions
        live = ~self._autoreset
        self._torques = np.where(live, applied, 0.0)
        self._states[live] = advance(cfg, self._states[live], self._torques[live])
        self._steps[live] += 1
        terminated = live & fallen(cfg, self._states)
        truncated = live & ~terminated & (self._steps >= self.max_episode_steps)
        rewards = np.where(live, reward(cfg, np.nan_to_num(self._states), self._torques), 0.0)
        rewards = np.where(terminated & ~np.all(np.isfinite(self._states), axis=1), -1.0, rewards)
        if np.any(self._autoreset):
            self._restart(self._autoreset.copy())
        self._autoreset = terminated | truncated
        info = {"state": self.states, "torque": self._torques.copy()}
        return self._observe(), rewards, terminated, truncated, info

    def render(self):
        """One frame per robot (``render_mode="rgb_array"``), else None."""
        if self.render_mode != "rgb_array":
            return None
        return tuple(
            render_rgb(self.config.params, s, t)
            for s, t in zip(self._states, self._torques, strict=True)
        )
