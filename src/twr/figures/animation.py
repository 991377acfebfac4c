"""A simulated run as a moving picture: the robot drawn to scale (:mod:`twr.figures.drawing`) beside
its pitch, speed and torque traces with a cursor at the current time.

:func:`load_run` reads a run directory written by ``twr simulate --out DIR``;
:func:`save` draws the frames on an Agg figure (no display) into a matplotlib animation writer:
GIF through Pillow, or MP4 through ffmpeg when it is installed.
"""

from __future__ import annotations

import ast
import math
import zipfile
from pathlib import Path

import numpy as np
from matplotlib import animation
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from twr.figures.drawing import RobotArtist
from twr.params import RobotParams, finite_real, whole_number
from twr.plants.model import THETA, XDOT
from twr.sim.simulate import Trajectory, load_npz
from twr.util.serialise import atomic_path

__all__ = [
    "FORMATS",
    "FPS_RANGE",
    "SPEED_RANGE",
    "load_run",
    "frame_times",
    "check_output",
    "check_rates",
    "write_frames",
    "save",
]

#: Output formats by file suffix.
FORMATS = (".gif", ".mp4")
#: Largest trajectory.npz read, bytes (a 600 s run at 1 ms is about 50 MB).
MAX_RUN_BYTES = 1 << 30
#: What reading a damaged or foreign trajectory.npz raises (empty, truncated, pickled...).
UNREADABLE = (OSError, ValueError, KeyError, TypeError, EOFError, zipfile.BadZipFile)
#: Frames per second of a video (a GIF frame lasts a whole number of ms: 1e-320 frames/s
#: made an infinite duration), and simulated seconds per video second (1e-320 made an
#: infinite frame count), both closed ranges.
FPS_RANGE = (0.1, 120.0)
SPEED_RANGE = (1e-3, 1e3)


def load_run(run_dir: str | Path) -> tuple[Trajectory, RobotParams]:
    """The trajectory and robot of a ``twr simulate --out DIR`` run (a single member)."""
    path = Path(run_dir) / "trajectory.npz"
    if not path.is_file():
        raise ValueError(
            f"RUN_DIR {run_dir} has no trajectory.npz (write one with twr simulate --out DIR)"
        )
    if path.stat().st_size > MAX_RUN_BYTES:
        raise ValueError(f"RUN_DIR {run_dir}: trajectory.npz is larger than {MAX_RUN_BYTES} bytes")
    try:
        traj = load_npz(path)
        params = RobotParams(**ast.literal_eval(traj.meta["params"]))
    except (*UNREADABLE, SyntaxError) as exc:  # truncated, empty, not ours, edited
        raise ValueError(
            f"RUN_DIR {run_dir}: trajectory.npz is not a run written by twr simulate --out "
            f"({type(exc).__name__}); write it again"
        ) from None
    if traj.batched:
        raise ValueError(f"RUN_DIR {run_dir} holds a batch; animate needs a single run")
    t, state, torque = (np.asarray(a) for a in (traj.t, traj.state, traj.torque))
    shapes_ok = t.ndim == 1 and len(t) >= 1 and state.shape == (len(t), 4)
    shapes_ok = shapes_ok and torque.shape == (len(t),)
    if not shapes_ok or not (np.isfinite(t).all() and np.all(np.diff(t) > 0)):
        raise ValueError(
            f"RUN_DIR {run_dir}: trajectory.npz holds no run of increasing finite times with "
            f"4 states and a torque each (t {t.shape}, state {state.shape}); write it again"
        )
    return traj, params


#: Most frames of an animation (each is drawn: 1e5 take hours).
MAX_FRAMES = 100_000


def frame_times(traj: Trajectory, fps: float, speed: float, max_frames: int) -> np.ndarray:
    """Sample indices of the frames: ``fps`` frames per second of video, ``speed`` seconds
    of simulation per second of video, at most ``max_frames`` (then spread evenly)."""
    fps = finite_real(fps, "fps", "frames/s", low=FPS_RANGE[0], high=FPS_RANGE[1])
    speed = finite_real(speed, "speed", low=SPEED_RANGE[0], high=SPEED_RANGE[1])
    max_frames = whole_number(max_frames, "max_frames", low=2, high=MAX_FRAMES)
    end = traj.end_time if math.isfinite(traj.end_time) else traj.t[-1]
    valid = np.flatnonzero(traj.t <= end + 1e-12)
    with np.errstate(all="ignore"):
        wanted_frames = end / speed * fps + 1
    frames = wanted_frames if math.isfinite(wanted_frames) else max_frames  # capped below
    n = int(min(max_frames, max(2, math.floor(min(frames, max_frames)))))
    wanted = np.linspace(0.0, traj.t[valid[-1]], n)
    return np.unique(np.searchsorted(traj.t[valid], wanted - 1e-12).clip(0, valid[-1]))


def _figure(traj: Trajectory, params: RobotParams):
    """The figure of an animation and its ``update(k)`` moving everything to sample k."""
    fig = Figure(figsize=(8, 4), dpi=80)
    FigureCanvasAgg(fig)
    # a fixed layout: constrained layout would be solved again for every frame
    grid = fig.add_gridspec(3, 2, width_ratios=(1.1, 1.0), left=0.07, right=0.98, bottom=0.12,
                            top=0.9, wspace=0.25, hspace=0.35)  # fmt: skip
    robot_ax = fig.add_subplot(grid[:, 0])
    robot_ax.set_xlabel("x (m)")
    robot_ax.set_yticks([])
    robot = RobotArtist(robot_ax, params)
    traces = [
        (np.degrees(traj.state[:, THETA]), "pitch (deg)"),
        (traj.state[:, XDOT], "speed (m/s)"),
        (traj.torque, "torque (N m)"),
    ]
    cursors = []
    for row, (y, label) in enumerate(traces):
        ax = fig.add_subplot(grid[row, 1])
        ax.plot(traj.t, y, lw=1)
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
        cursors.append(ax.axvline(0.0, color="tab:red", lw=1))
        if row == len(traces) - 1:
            ax.set_xlabel("t (s)")
    title = fig.suptitle("")

    def update(k: int) -> None:
        robot.update(traj.state[k], float(traj.torque[k]))
        for cursor in cursors:
            cursor.set_xdata([traj.t[k], traj.t[k]])
        title.set_text(f"{traj.meta.get('controller', '')}  t = {traj.t[k]:.2f} s")

    return fig, update


def check_output(path: str | Path) -> Path:
    """The output path if its format can be written here: ``.gif`` always (Pillow), ``.mp4``
    only where ffmpeg is installed; otherwise a ``ValueError`` saying what to do."""
    path = Path(path)
    if path.suffix.lower() not in FORMATS:
        raise ValueError(f"--out must end in one of {FORMATS}; got {path.name!r}")
    if path.suffix.lower() == ".mp4" and not animation.writers.is_available("ffmpeg"):
        raise ValueError(
            "--out .mp4 needs ffmpeg, which is not installed (apt-get install ffmpeg); "
            "write a .gif instead"
        )
    return path


def save(
    traj: Trajectory,
    params: RobotParams,
    path: str | Path,
    *,
    fps: float = 20.0,
    speed: float = 1.0,
    max_frames: int = 300,
) -> int:
    """Write the animation of one run (see the module) with a matplotlib animation writer:
    ``.gif`` through Pillow, ``.mp4`` through ffmpeg (:func:`check_output`). ``speed`` is in
    simulated s per video s. Returns the number of frames.

    Each frame is drawn once, straight into the writer (a FuncAnimation would draw it twice).
    """
    path = check_output(path)
    check_rates(fps, speed, max_frames)
    frames = frame_times(traj, fps, speed, max_frames)
    fig, update = _figure(traj, params)
    return write_frames(fig, update, frames, path, fps)


def check_rates(fps: float, speed: float, max_frames: int) -> None:
    """A ``ValueError`` naming ``fps`` (frames/s), ``speed`` (simulated s per video s) or
    ``max_frames`` outside its range (:data:`FPS_RANGE`, :data:`SPEED_RANGE`, >= 2)."""
    for name, value, (low, high), unit in (
        ("fps", fps, FPS_RANGE, "frames/s"),
        ("speed", speed, SPEED_RANGE, "s/s"),
    ):
        number = value if isinstance(value, int | float) and not isinstance(value, bool) else None
        if number is None or not (math.isfinite(number) and low <= number <= high):
            raise ValueError(
                f"{name} must be a number in [{low:g}, {high:g}] {unit}; got {value!r}"
            )
    if not (isinstance(max_frames, int) and max_frames >= 2):
        raise ValueError(f"max_frames must be an integer >= 2; got {max_frames!r}")


def write_frames(fig: Figure, update, frames, path: str | Path, fps: float) -> int:
    """Draw ``update(k)`` for each sample index of ``frames`` on ``fig`` straight into the
    writer of ``path``'s format (:func:`check_output`), written to a temporary name and
    renamed; returns the number of frames."""
    path = check_output(path)
    if path.suffix.lower() == ".gif":
        writer = animation.PillowWriter(fps=fps)
    else:
        writer = animation.FFMpegWriter(fps=fps)
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(path) as tmp, writer.saving(fig, str(tmp), dpi=fig.dpi):
        for k in frames:
            update(int(k))
            writer.grab_frame()
    return len(frames)
