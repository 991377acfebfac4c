"""Driving a path: the turning loop of a robot, a law and a path under the pure-pursuit tracker
(:mod:`.pursuit`), started at rest upright on the path's first waypoint, heading along its
first segment (``twr drive``)."""

from __future__ import annotations

import math

import numpy as np

from twr.controllers.turning import TurningController
from twr.params import RobotParams
from twr.plants.turning import FULL_STATE_SIZE, POSE_X, POSE_Y, PSI
from twr.sim.loop import MAX_STEPS, checked_grid, positive_number
from twr.sim.paths import Path
from twr.sim.pursuit import DEFAULT_PERIOD_S, pursuit_for_robot
from twr.sim.turning_loop import TurningLoop

__all__ = ["HORIZON_FACTOR", "HORIZON_EXTRA_S", "drive_horizon", "start_on_path", "drive_loop"]

#: The default horizon of a drive: this many times the path's length at the cruise speed,
#: plus :data:`HORIZON_EXTRA_S` (the start, the stop and the slower turns), s.
HORIZON_FACTOR = 1.5
HORIZON_EXTRA_S = 10.0


def drive_horizon(path: Path, speed: float, dt: float) -> float:
    """The default horizon (s) of driving ``path`` at ``speed`` (m/s), a whole number of steps
    of ``dt`` (s)."""
    seconds = HORIZON_FACTOR * path.length / speed + HORIZON_EXTRA_S
    steps = seconds / positive_number("dt", dt, "s")
    if not steps <= MAX_STEPS:
        raise ValueError(
            f"speed = {speed:g} m/s and dt = {dt:g} s make the drive's {seconds:.4g} s "
            f"{steps:.3g} steps, more than {MAX_STEPS:.0e}: give a larger speed or dt, or a "
            "t_final"
        )
    return math.ceil(steps) * dt


def start_on_path(path: Path, pitch: float = 0.0) -> np.ndarray:
    """The full state (8,) at rest on the path's first waypoint, heading along its first
    segment, pitched by ``pitch`` (rad)."""
    x0, y0, heading = path.start
    state = np.zeros(FULL_STATE_SIZE)
    state[POSE_X], state[POSE_Y], state[PSI] = x0, y0, heading
    state[2] = pitch
    return state


def drive_loop(
    params: RobotParams,
    controller: TurningController,
    path: Path,
    speed: float,
    *,
    dt: float = 2e-3,
    t_final: float | None = None,
    lookahead: float | None = None,
    torque_limit: float | None = None,
    mu: float | None = None,
    record_every: int = 1,
) -> TurningLoop:
    """The loop that drives ``path`` at the cruise ``speed`` (m/s): the tracker of
    :func:`twr.sim.pursuit.pursuit_for_robot` sampled every :data:`DEFAULT_PERIOD_S` (rounded
    to whole steps of ``dt``, s), the horizon :func:`drive_horizon` unless ``t_final`` (s) is
    given."""
    speed = positive_number("speed", speed, "m/s")
    horizon = drive_horizon(path, speed, dt) if t_final is None else t_final
    horizon, dt = checked_grid(horizon, dt)
    steps = max(1, round(DEFAULT_PERIOD_S / dt))
    tracker = pursuit_for_robot(path, params, speed, lookahead=lookahead, mu=mu, period=steps * dt)
    return TurningLoop(
        params=params,
        controller=controller,
        t_final=horizon,
        dt=dt,
        reference=tracker,
        torque_limit=torque_limit,
        mu=mu,
        record_every=record_every,
    )
