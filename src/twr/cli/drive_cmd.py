"""``twr drive PATH|figure-eight|lane-change``: the turning robot follows a path under the
pure-pursuit tracker (twr.sim.pursuit) and the turning LFB law or LQR; prints how closely it
followed (the cross-track error at every integration step), its pitch, torques and contact
forces, and with --out writes the path and track figure, a top-down animation and the run."""

from __future__ import annotations

from twr.analysis.turning import drive_summary
from twr.cli.common import (
    add_robot_options,
    display,
    number,
    output_folder,
    print_json,
    robot_from_args,
)
from twr.cli.controller_options import add_controller_option
from twr.cli.run_options import add_t_final, add_torque_limit
from twr.design import lfb_turning, lqr_turning
from twr.figures.plotting import figure_png
from twr.figures.turning_plots import plot_turning_run, save_drive_animation
from twr.sim.drive import drive_loop, start_on_path
from twr.sim.paths import BUILTIN_PATHS, path_of
from twr.sim.turning import METHODS, simulate_turning
from twr.util.outputs import check_output_folder, command_output
from twr.util.provenance import provenance
from twr.util.serialise import write_atomic, write_json

#: The files of --out.
OUTPUT_FILES = ("path.png", "drive.gif", "trajectory.csv", "trajectory.npz", "metrics.json")
#: The range of --speed, m/s (closed), and of --lookahead, m.
SPEED_RANGE = (0.05, 5.0)
LOOKAHEAD_RANGE = (0.05, 100.0)


def register(sub) -> None:
    """Add the ``drive`` command to the subparsers ``sub``."""
    p = sub.add_parser(
        "drive",
        help="follow a path with the turning robot (pure pursuit)",
        description="Drive the turning robot (docs/turning.md) along PATH: a built-in path "
        f"({', '.join(sorted(BUILTIN_PATHS))}) or a waypoint file (CSV with the header x_m,y_m, "
        "or TOML with a [path] table of the arrays x_m and y_m). The robot starts at rest on the "
        "first waypoint heading along the first segment; a pure-pursuit tracker turns the path "
        "into speed and yaw-rate references, its turns kept to half the inner wheel's lift-off.",
    )
    p.add_argument("path", metavar="PATH", help="figure-eight, lane-change or a .csv/.toml file")
    add_robot_options(p)
    add_controller_option(p, default="lfb", help="the law (default lfb: the turning LFB law)")
    p.add_argument(
        "--speed",
        type=number(*SPEED_RANGE, unit="m/s", low_open=False, high_open=False),
        default=0.5,
        metavar="V",
        help=f"cruise speed, m/s, in [{SPEED_RANGE[0]:g}, {SPEED_RANGE[1]:g}] (default 0.5)",
    )
    p.add_argument(
        "--lookahead",
        type=number(*LOOKAHEAD_RANGE, unit="m", low_open=False, high_open=False),
        default=None,
        metavar="M",
        help="the tracker's lookahead, m (default: the track width 2 d or 1 s of cruise, the "
        "longer)",
    )
    add_torque_limit(p, "each motor's torque limit, N m (default none)")
    p.add_argument(
        "--mu",
        type=number(0, 10, unit="", high_open=False),
        default=None,
        help="friction coefficient of the floor: the run ends when a wheel slips (default: "
        "the friction demand is only reported)",
    )
    add_t_final(p, None, "horizon, s (default: 1.5 times the path at the cruise speed, plus 10 s)")
    p.add_argument(
        "--dt",
        type=number(0, 0.1, unit="s", high_open=False),
        default=2e-3,
        metavar="S",
        help="integration step, s (default 0.002; the tracker samples every 0.01 s)",
    )
    p.add_argument(
        "--method",
        choices=METHODS,
        default="rk4",
        help="fixed-step RK4 (default) or the adaptive DOP853 reference",
    )
    p.add_argument(
        "--max-frames",
        type=number(2, 10000, low_open=False, high_open=False, integer=True),
        default=200,
        metavar="N",
        help="at most this many frames in drive.gif (default 200)",
    )
    p.add_argument(
        "--out", metavar="DIR", default=None, help=f"write {', '.join(OUTPUT_FILES)} here"
    )
    p.add_argument("--json", action="store_true", help="print JSON for scripts")
    p.set_defaults(run=run)


def run(args) -> int:
    """Drive, print the summary (or JSON) and write the files of --out."""
    out = None if args.out is None else output_folder(args.out)
    if out is not None:
        check_output_folder(out, "drive", OUTPUT_FILES)
    path = path_of(args.path)
    robot = robot_from_args(args)
    params = robot.params
    params.require_turning("twr drive")
    controller = lfb_turning(params) if args.controller == "lfb" else lqr_turning(params)
    spec = drive_loop(
        params,
        controller,
        path,
        args.speed,
        dt=args.dt,
        t_final=args.t_final,
        lookahead=args.lookahead,
        torque_limit=args.torque_limit,
        mu=args.mu,
    )
    traj = simulate_turning(spec, start_on_path(path), method=args.method).until_end()
    summary = drive_summary(traj)
    report = {
        **summary,
        "path": path.describe(),
        "controller": controller.name,
        "gains": controller.describe(),
        "tracker": spec.reference.describe(),
        "inputs": provenance(
            getattr(args, "argv", None),
            robot=params.to_dict(turning=True),
            controllers={controller.name: controller.describe()},
            run={
                "path": args.path,
                "speed_m_s": args.speed,
                "t_final_s": spec.t_final,
                "dt_s": args.dt,
                "torque_limit_per_wheel_Nm": args.torque_limit,
                "mu": args.mu,
                "method": args.method,
            },
        ),
    }
    if out is not None:
        report["out"] = str(out)
        with command_output(out, "drive", OUTPUT_FILES) as staging:
            title = f"{controller.name} on {path.name}"
            fig = plot_turning_run(traj, path, title=title)
            write_atomic(staging / "path.png", figure_png(fig, dpi=110))
            save_drive_animation(
                traj, params, staging / "drive.gif", path=path, max_frames=args.max_frames
            )
            traj.to_csv(staging / "trajectory.csv")
            traj.to_npz(staging / "trajectory.npz")
            write_json(staging / "metrics.json", {k: v for k, v in report.items() if k != "out"})
    if args.json:
        print_json(report)
        return 0
    done = "completed" if summary["completed"] else "not completed"
    print(f"{controller.name} on {path.name} ({path.length:.4g} m): {done}; {traj.message}")
    for key in (
        "cross_track_rms_m",
        "max_cross_track_m",
        "max_pitch_deg",
        "peak_friction_demand",
        "min_normal_force_N",
        "time_s",
    ):
        print(f"  {key:<24} {display(summary[key])}")
    torques = summary["peak_torque_Nm"]
    print(
        f"  {'peak_torque_Nm':<24} left {display(torques['left'])}, right "
        f"{display(torques['right'])}"
    )
    if out is not None:
        print(f"wrote {out}/{', '.join(OUTPUT_FILES)}")
    return 0
