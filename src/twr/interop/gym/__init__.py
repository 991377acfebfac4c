"""Gymnasium environments of twr: importing this package registers ``twr/Balance-v0``.

>>> import gymnasium, twr.interop.gym
>>> env = gymnasium.make("twr/Balance-v0", observation="sensor", control_rate=100.0)
>>> envs = gymnasium.make_vec(
...     "twr/Balance-v0", num_envs=64, vectorization_mode="vector_entry_point"
... )

``gymnasium.make`` gives :class:`~twr.interop.gym.env.BalanceEnv` (with Gymnasium's time limit);
``make_vec(..., vectorization_mode="vector_entry_point")`` gives
:class:`~twr.interop.gym.vector.BalanceVectorEnv`, which steps the whole batch through the C engine.
"""

from __future__ import annotations

import gymnasium

from twr.interop.gym.config import BalanceConfig, make_config
from twr.interop.gym.env import BalanceEnv
from twr.interop.gym.vector import MAX_EPISODE_STEPS, BalanceVectorEnv

__all__ = ["ENV_ID", "BalanceConfig", "BalanceEnv", "BalanceVectorEnv", "make_config"]

#: The registered environment id.
ENV_ID = "twr/Balance-v0"

if ENV_ID not in gymnasium.registry:
    gymnasium.register(
        id=ENV_ID,
        entry_point="twr.interop.gym.env:BalanceEnv",
        vector_entry_point="twr.interop.gym.vector:BalanceVectorEnv",
        max_episode_steps=MAX_EPISODE_STEPS,
    )
