"""What every writer of the page's vectors shares (gen_web_vectors.py, reaction_vectors.py,
feedback_vectors.py): numbers as JSON-ready lists, and the random physical states at which
the laws are sampled."""

from __future__ import annotations

import numpy as np

from twr.params import RobotParams


def floats(a) -> list:
    """The numbers of ``a``, flattened, as Python floats."""
    return [float(v) for v in np.asarray(a, dtype=float).reshape(-1)]


def rows(a) -> list:
    """The rows of the 2-d ``a`` as lists of floats."""
    return [floats(r) for r in np.asarray(a, dtype=float)]


def random_states(p: RobotParams, rng: np.random.Generator, n: int, pitch_max: float):
    """``n`` physical states of the robot ``p`` (x, xdot, theta, thetadot) drawn uniformly in
    a normalised box (q in [-1, 1], q' in [-2, 2], theta in +-``pitch_max`` rad, theta' in
    [-3, 3]), and a speed reference for each (0, 0.4 or -1 m/s)."""
    states = np.column_stack(
        [
            rng.uniform(-1, 1, n),
            rng.uniform(-2, 2, n) * p.speed_scale,
            rng.uniform(-pitch_max, pitch_max, n),
            rng.uniform(-3, 3, n) / p.time_scale,
        ]
    )
    return states, rng.choice([0.0, 0.4, -1.0], n)
