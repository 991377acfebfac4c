"""``twr compare``: the LFB law and the LQR from the same start, one figure and one metrics
table (the library is :mod:`twr.figures.compare`)."""

from __future__ import annotations

from twr.analysis.metrics import SUMMARY_LABELS
from twr.cli.common import (
    add_plant_option,
    add_robot_options,
    output_folder,
    print_json,
    robot_from_args,
)
from twr.cli.controller_options import (
    add_lfb_options,
    add_lqr_options,
    lfb_from_args,
    lqr_from_args,
)
from twr.cli.run_options import add_run_options, run_inputs, run_kwargs, start_state
from twr.util.outputs import check_output_folder, command_output
from twr.util.serialise import write_json

#: The files of --out (a folder holding these only is a previous output of the command).
OUTPUT_FILES = ("figure.png", "metrics.json")


def register(sub) -> None:
    p = sub.add_parser(
        "compare",
        help="LFB and LQR from the same start, side by side",
        description="Simulate the LFB law and the LQR from the same start on the same robot "
        "(same horizon, torque limit and feedback path); print one metrics table and, with "
        "--out, write figure.png and metrics.json.",
    )
    add_robot_options(p)
    add_plant_option(p)
    add_lfb_options(p)
    add_lqr_options(p)
    add_run_options(p)
    p.add_argument("--out", metavar="DIR", default=None, help="write figure.png, metrics.json")
    p.add_argument("--json", action="store_true", help="print JSON for scripts")
    p.set_defaults(run=run)


def run(args) -> int:
    from twr.figures.compare import compare, metrics_table
    from twr.figures.plotting import figure_png, plot_transient
    from twr.util.serialise import write_atomic

    out = None if args.out is None else output_folder(args.out)
    if out is not None:  # before the runs: a folder it must not write into is refused at once
        check_output_folder(out, "compare", OUTPUT_FILES)
    robot = robot_from_args(args)
    controllers = [lfb_from_args(robot, args), lqr_from_args(robot, args)]
    results = compare(robot.params, controllers, start_state(args), **run_kwargs(args, robot))
    report = {
        "start_pitch_deg": args.pitch0,
        "controllers": {r.name: r.metrics for r in results},
        "inputs": run_inputs(args, robot, controllers),
    }
    if out is not None:
        fig = plot_transient(
            [r.trajectory for r in results],
            [r.name for r in results],
            title=f"{' vs '.join(r.name for r in results)} from {args.pitch0:g} deg",
        )
        with command_output(out, "compare", OUTPUT_FILES) as staging:  # one set, or none
            write_atomic(staging / "figure.png", figure_png(fig, dpi=120))
            write_json(staging / "metrics.json", report)
    if args.json:
        print_json(report)
        return 0
    print(metrics_table(results, SUMMARY_LABELS))
    if out is not None:
        print(f"wrote {out}/figure.png, metrics.json")
    return 0
