"""A law with white Gaussian noise on its torque: the torque-noise kind of the arena."""

from __future__ import annotations

import numpy as np

from twr.controllers.base import ControlOutput

__all__ = ["TorqueNoise"]


class TorqueNoise:
    """``inner``'s torque plus white Gaussian noise of std ``std`` (N m; a number, or one per
    member of the batch) at each call (each control instant of a sampled loop), drawn from
    a generator seeded by ``seed``: the same batch for the same seed."""

    def __init__(self, inner, std, seed: int):
        self.inner, self.std = inner, np.asarray(std, dtype=float)
        self.name = f"{getattr(inner, 'name', type(inner).__name__)} + torque noise"
        self._rng = np.random.default_rng(seed)

    def __call__(self, state, speed_ref: float = 0.0) -> ControlOutput:
        out = self.inner(state, speed_ref)
        torque = np.asarray(out.torque, dtype=float)
        noise = self._rng.standard_normal(torque.shape)
        std = self.std.reshape(self.std.shape + (1,) * (torque.ndim - self.std.ndim))
        return ControlOutput(torque + std * noise, out.status)

    def lyapunov(self, state, speed_ref: float = 0.0):
        return self.inner.lyapunov(state, speed_ref)
