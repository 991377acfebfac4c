"""What the entrants that keep a memory between samples share (the PID cascade's integrators,
the MPCs' warm starts): a control period, a per-member memory and ``reset()``.

Such a law advances its memory once per call, so it must run sampled at its own period
(``simulate(..., control_period=ctrl.control_period)``, where the engines call it once per
period with the whole batch) and be reset before each run. A call with a batch of another
shape than the memory's starts a new memory (a new run); ``reset()`` makes that explicit.
The laws without memory have ``control_period = None`` (continuous or sampled alike).
"""

from __future__ import annotations

import numpy as np

from twr.params import finite_real

__all__ = ["SampledMemory", "DEFAULT_CONTROL_PERIOD", "control_period"]

#: The arena's control rate: 200 Hz, the rate of a hobby robot's control loop.
DEFAULT_CONTROL_PERIOD = 1.0 / 200.0


def control_period(period) -> float:
    """``period`` (s) checked: a finite number > 0 and at most 1 s."""
    period = finite_real(period, "control_period", "s", positive=True)
    if period > 1.0:
        raise ValueError(f"control_period must be in (0, 1] s; got {period!r}")
    return period


class SampledMemory:
    """A per-member memory of ``width`` numbers, initialised by ``start(shape)`` when first
    needed or when the batch shape changes."""

    def __init__(self, width: int, start=None) -> None:
        self.width = width
        self._start = start or (lambda shape: np.zeros((*shape, width)))
        self.values: np.ndarray | None = None

    def reset(self) -> None:
        """Forget the memory: the next call starts a run."""
        self.values = None

    def current(self, shape: tuple[int, ...]) -> np.ndarray:
        """The memory for a batch of ``shape`` (a fresh one if the shape is new)."""
        if self.values is None or self.values.shape[:-1] != tuple(shape):
            self.values = self._start(tuple(shape))
        return self.values
