"""Figures of a turning run (:class:`twr.sim.turning.TurningTrajectory`): the floor seen from
above with the path and the track driven, beside the speed, yaw rate, pitch and the two
motors' torques against time; and the same run as a top-down animation, the robot drawn to
scale (its axle 2 d wide, its wheels 2 r long) with the track behind it."""

from __future__ import annotations

import math
from pathlib import Path as FilePath

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from twr.figures.animation import check_rates, frame_times, write_frames
from twr.params import RobotParams
from twr.plants.turning import POSE_X, POSE_Y, PSI
from twr.sim.paths import Path
from twr.sim.turning import TurningTrajectory

__all__ = ["plot_turning_run", "save_drive_animation", "robot_outline"]


def _floor(ax, traj: TurningTrajectory, path: Path | None) -> None:
    """The path (dashed), the track and its start and end on the axes ``ax`` (m, equal)."""
    if path is not None:
        ax.plot(*path.points.T, "--", color="0.5", lw=1.2, label=f"path ({path.name})")
    ax.plot(traj.state[:, POSE_X], traj.state[:, POSE_Y], color="tab:blue", lw=1.5, label="track")
    ax.plot(traj.state[0, POSE_X], traj.state[0, POSE_Y], "o", color="tab:green", label="start")
    valid = np.flatnonzero(np.isfinite(traj.state[:, POSE_X]))
    if valid.size:
        last = traj.state[valid[-1]]
        ax.plot(last[POSE_X], last[POSE_Y], "s", color="tab:red", label="end")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("X (m)")
    ax.set_ylabel("Y (m)")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize="small")


def plot_turning_run(
    traj: TurningTrajectory, path: Path | None = None, title: str | None = None
) -> Figure:
    """The floor from above (the path, when given, and the track), and against time the speed
    and yaw rate with their references, the pitch and each motor's torque."""
    fig = Figure(figsize=(11, 8), constrained_layout=True)
    grid = fig.add_gridspec(4, 2, width_ratios=(1.2, 1.0))
    _floor(fig.add_subplot(grid[:, 0]), traj, path)
    ax_v = fig.add_subplot(grid[0, 1])
    ax_w, ax_p, ax_t = (fig.add_subplot(grid[i, 1], sharex=ax_v) for i in (1, 2, 3))
    t = traj.t
    ax_v.plot(t, traj.speed, label="speed")
    ax_v.plot(t, traj.reference[:, 0], "--", color="0.4", lw=0.9, label="reference")
    ax_v.set_ylabel("speed v (m/s)")
    ax_w.plot(t, traj.yaw_rate, label="yaw rate")
    ax_w.plot(t, traj.reference[:, 1], "--", color="0.4", lw=0.9, label="reference")
    ax_w.set_ylabel("yaw rate ψ̇ (rad/s)")
    ax_p.plot(t, np.degrees(traj.theta))
    ax_p.set_ylabel("pitch θ (deg)")
    ax_t.plot(t, traj.torque[:, 0], label="left τ_L")
    ax_t.plot(t, traj.torque[:, 1], label="right τ_R")
    ax_t.set_ylabel("torque (N m)")
    ax_t.set_xlabel("time t (s)")
    for ax in (ax_v, ax_w, ax_t):
        ax.legend(loc="best", fontsize="small")
    for ax in (ax_v, ax_w, ax_p, ax_t):
        ax.grid(True, alpha=0.3)
    if title:
        fig.suptitle(title)
    return fig


def robot_outline(
    params: RobotParams, x: float, y: float, heading: float
) -> tuple[np.ndarray, np.ndarray]:
    """(axle (2, 2), wheels (2, 2, 2)): the axle from wheel to wheel and each wheel's footprint
    (a segment 2 r long along the heading) of the robot at (x, y) heading ``heading``, in m."""
    forward = np.array([math.cos(heading), math.sin(heading)])
    left = np.array([-forward[1], forward[0]])
    centre = np.array([x, y])
    hubs = [centre + params.d * left, centre - params.d * left]
    axle = np.array(hubs)
    wheels = np.array([[hub - params.r * forward, hub + params.r * forward] for hub in hubs])
    return axle, wheels


def save_drive_animation(
    traj: TurningTrajectory,
    params: RobotParams,
    out: str | FilePath,
    *,
    path: Path | None = None,
    fps: float = 20.0,
    speed: float = 1.0,
    max_frames: int = 300,
) -> int:
    """The run seen from above as a GIF (or MP4 with ffmpeg; :mod:`.animation`'s writer): the
    path, the track so far and the robot to scale. Returns the number of frames."""
    check_rates(fps, speed, max_frames)
    frames = frame_times(traj, fps, speed, max_frames)
    fig = Figure(figsize=(6, 6), dpi=80)
    FigureCanvasAgg(fig)
    ax = fig.add_axes((0.12, 0.1, 0.83, 0.8))
    if path is not None:
        ax.plot(*path.points.T, "--", color="0.6", lw=1.0)
    xy = traj.state[:, [POSE_X, POSE_Y]]
    finite = xy[np.all(np.isfinite(xy), axis=1)]
    points = finite if path is None else np.vstack([finite, path.points])
    margin = 2.0 * max(params.d, params.r) + 0.05
    low, high = points.min(axis=0) - margin, points.max(axis=0) + margin
    ax.set_xlim(low[0], high[0])
    ax.set_ylim(low[1], high[1])
    ax.set_aspect("equal")
    ax.set_xlabel("X (m)")
    ax.set_ylabel("Y (m)")
    ax.grid(True, alpha=0.3)
    (track,) = ax.plot([], [], color="tab:blue", lw=1.5)
    (axle,) = ax.plot([], [], color="0.2", lw=2.0)
    wheels = [ax.plot([], [], color="k", lw=4.0, solid_capstyle="butt")[0] for _ in range(2)]
    title = fig.suptitle("")

    def update(k: int) -> None:
        state = traj.state[k]
        track.set_data(xy[: k + 1, 0], xy[: k + 1, 1])
        if np.all(np.isfinite(state[[POSE_X, POSE_Y, PSI]])):
            line, feet = robot_outline(params, state[POSE_X], state[POSE_Y], state[PSI])
            axle.set_data(line[:, 0], line[:, 1])
            for artist, foot in zip(wheels, feet, strict=True):
                artist.set_data(foot[:, 0], foot[:, 1])
        title.set_text(f"{traj.meta.get('controller', '')}  t = {traj.t[k]:.2f} s")

    return write_frames(fig, update, frames, out, fps)
