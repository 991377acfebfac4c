"""What a sampled controller sees: measurement noise and a transport delay.

A :class:`SensorModel` describes the feedback path of a sampled loop (``simulate(...,
control_period=..., sensor=...)``): at every control instant the controller receives the
true state plus white Gaussian noise, and the torque it computes reaches the wheels
``delay_periods`` control periods later (until then the motors apply 0 N m). The noise of each
member is drawn from its own generator seeded by (seed, member index), so a member's run does
not depend on the rest of the batch, and both integrators see the same samples.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from twr.params import real_array, whole_number
from twr.plants.model import STATE_SIZE, STATE_UNITS

__all__ = ["SensorModel", "DelayLine", "MAX_DELAY_PERIODS"]


#: Longest transport delay, control periods: each member queues that many outputs (1e9 asked
#: for tens of GB); 10000 periods is 10 s at 1 kHz.
MAX_DELAY_PERIODS = 10_000


@dataclass(frozen=True)
class SensorModel:
    """Noise and delay of the feedback path of a sampled controller.

    Parameters
    ----------
    noise_std : tuple of 4 floats
        Standard deviation of the noise added to each state component at each control
        instant, in the state's units (m, m/s, rad, rad/s); zeros for exact measurements.
    delay_periods : int
        Transport delay from measurement to torque, in control periods, in
        [0, :data:`MAX_DELAY_PERIODS`].
    seed : int
        Seed of the noise (member i uses the generator seeded by (seed, i)).
    """

    noise_std: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
    delay_periods: int = 0
    seed: int = 0

    def __post_init__(self) -> None:
        std = tuple(float(s) for s in real_array(self.noise_std, "noise_std", finite=False).ravel())
        if len(std) != STATE_SIZE or not all(math.isfinite(s) and s >= 0 for s in std):
            units = ", ".join(STATE_UNITS)
            raise ValueError(
                f"noise_std must be 4 finite numbers >= 0 ({units}); got {self.noise_std!r}"
            )
        object.__setattr__(self, "noise_std", std)
        delay = self.delay_periods
        if not (
            isinstance(delay, int | np.integer)
            and not isinstance(delay, bool)
            and 0 <= delay <= MAX_DELAY_PERIODS
        ):
            raise ValueError(
                f"delay_periods must be an integer in [0, {MAX_DELAY_PERIODS}] (control "
                f"periods); got {delay!r}"
            )
        if not (
            isinstance(self.seed, int | np.integer)
            and not isinstance(self.seed, bool)
            and 0 <= self.seed < 2**63
        ):
            raise ValueError(f"seed must be an integer in [0, 2^63); got {self.seed!r}")

    def noise(self, n_members: int, n_samples: int) -> np.ndarray:
        """Noise of every member at every control instant, shape (n_members, n_samples, 4)."""
        std = np.asarray(self.noise_std)
        if not np.any(std):
            return np.zeros((n_members, n_samples, STATE_SIZE))
        return np.stack(
            [
                np.random.default_rng((int(self.seed), i)).standard_normal((n_samples, STATE_SIZE))
                * std
                for i in range(n_members)
            ]
        )


class DelayLine:
    """A FIFO of control outputs ``delay`` periods long, primed with zero torque: push the
    newest output, get the one computed ``delay`` control instants ago."""

    def __init__(self, delay: int, idle):
        delay = whole_number(delay, "delay", high=MAX_DELAY_PERIODS)
        self._queue = deque([idle] * delay)

    def push(self, output):
        """Queue ``output`` and return the output to apply now."""
        self._queue.append(output)
        return self._queue.popleft()
