"""``twr animate RUN_DIR --out run.gif|run.mp4``: a run of ``twr simulate --out`` as an
animation (the library is :mod:`twr.figures.animation`)."""

from __future__ import annotations

from twr.cli.common import CliError, number, output_file


def register(sub) -> None:
    p = sub.add_parser(
        "animate",
        help="animate a simulated run (GIF, or MP4 with ffmpeg)",
        description="Draw the robot of RUN_DIR (written by twr simulate --out) to scale with "
        "its pitch, speed and torque traces; GIF through Pillow, MP4 where ffmpeg exists.",
    )
    p.add_argument("run_dir", metavar="RUN_DIR", help="directory with trajectory.npz")
    p.add_argument("--out", required=True, metavar="FILE.gif|FILE.mp4", help="output file")
    p.add_argument(
        "--fps", type=number(0, 120, unit="frames/s", high_open=False), default=20.0,
        help="frames per second of the video (default 20)",
    )  # fmt: skip
    p.add_argument(
        "--speed", type=number(0, 1000, unit="s/s", high_open=False), default=1.0,
        help="simulated seconds per video second (default 1)",
    )  # fmt: skip
    p.add_argument(
        "--max-frames",
        type=number(2, 10000, low_open=False, high_open=False, integer=True),
        default=300,
        help="at most this many frames, spread over the run (default 300)",
    )
    p.set_defaults(run=run)


def run(args) -> int:
    from twr.figures.animation import FPS_RANGE, SPEED_RANGE, check_output, load_run, save

    for option, value, (low, high), unit in (
        ("--fps", args.fps, FPS_RANGE, "frames/s"),
        ("--speed", args.speed, SPEED_RANGE, "s/s"),
    ):  # the library's ranges (imported here: matplotlib loads with them)
        if not low <= value <= high:
            raise CliError(f"{option} must be in [{low:g}, {high:g}] {unit}; got {value:g}")
    check_output(output_file(args.out))
    traj, params = load_run(args.run_dir)
    n = save(traj, params, args.out, fps=args.fps, speed=args.speed, max_frames=args.max_frames)
    print(f"wrote {args.out} ({n} frames at {args.fps:g} frames/s)")
    return 0
