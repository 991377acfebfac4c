"""``twr simulate``: one closed-loop run, a metrics table, the trajectory and its figure."""

from __future__ import annotations

import math
from dataclasses import asdict

from twr.analysis.margins import controller_margins
from twr.analysis.metrics import SUMMARY_LABELS, summary
from twr.cli.common import (
    CliError,
    add_plant_option,
    add_robot_options,
    display,
    output_folder,
    print_json,
    robot_from_args,
)
from twr.cli.controller_options import (
    add_controller_option,
    add_lfb_options,
    add_lqr_options,
    controller_from_args,
    start_outside_certified_tilt,
)
from twr.cli.hardware_options import add_hardware_options, hardware_inputs, hardware_kwargs
from twr.cli.run_options import (
    add_disturbance_options,
    add_run_options,
    disturbance_kwargs,
    run_inputs,
    run_kwargs,
    start_state,
)
from twr.cli.simulate_turning import (
    add_turning_options,
    check_planar_options,
    run_turning,
    write_run_files,
)
from twr.figures.plotting import plot_transient
from twr.sim.simulate import ENGINES, simulate
from twr.util.outputs import check_output_folder

#: The files of --out (a folder holding these only is a previous output of the command).
OUTPUT_FILES = ("trajectory.csv", "trajectory.npz", "metrics.json", "figure.png")


def register(sub) -> None:
    """Add the ``simulate`` command to the subparsers ``sub``."""
    p = sub.add_parser(
        "simulate",
        help="simulate one closed-loop run",
        description="Simulate the paper's robot (or another) under the LFB or "
        "LQR controller designed for the plant; print metrics, write the trajectory (CSV, "
        "NPZ) and a figure. --model 3d runs the turning robot (docs/turning.md) tracking "
        "--speed-ref and --yaw-rate-ref (or the profile of --ref-file).",
    )
    add_controller_option(
        p, required=False, help="the law (required with --model planar; --model 3d: default lfb)"
    )
    add_robot_options(p)
    add_plant_option(p)
    add_lfb_options(p)
    add_lqr_options(p)
    add_run_options(p, pitch_required=False)
    add_disturbance_options(p)
    add_hardware_options(p)
    add_turning_options(p)
    p.add_argument(
        "--engine",
        choices=ENGINES,
        default="auto",
        help="fixed-step engine: libtwr (c), the numpy reference, or auto (default: c when it "
        "implements the loop); metrics.json records the one used",
    )
    p.add_argument(
        "--out",
        metavar="DIR",
        default=None,
        help="write trajectory.csv, trajectory.npz, metrics.json and figure.png here",
    )
    p.add_argument("--json", action="store_true", help="print JSON for scripts")
    p.set_defaults(run=run)


def run(args) -> int:
    """Simulate, print the metrics table (or JSON) and write the files of --out."""
    if args.model == "3d":
        return run_turning(args, OUTPUT_FILES)
    check_planar_options(args)
    if args.method == "reference" and args.engine != "auto":  # it would be ignored
        raise CliError(
            f"--engine {args.engine} picks the fixed-step RK4 (--method rk4); --method reference "
            "is scipy's DOP853: give one of them"
        )
    out = None if args.out is None else output_folder(args.out)
    if out is not None:  # before the run: a folder it must not write into is refused at once
        check_output_folder(out, "simulate", OUTPUT_FILES)
    robot = robot_from_args(args)
    params = robot.params
    controller = controller_from_args(robot, args)
    state0 = start_state(args)
    outside = start_outside_certified_tilt(controller, state0, args.speed_ref)
    hardware = hardware_kwargs(args, robot)
    run_args = {**run_kwargs(args, robot), **hardware, **disturbance_kwargs(args)}
    traj = simulate(
        params=params, controller=controller, initial_state=state0, engine=args.engine, **run_args
    )
    traj = traj.until_end()
    metrics = summary(traj)
    gains = controller.describe()
    report = {
        "controller": controller.name,
        "plant": robot.plant.name,
        **gains,
        **controller_margins(params, controller, robot.plant),
        **metrics,
    }
    if hasattr(controller, "in_region"):
        report["start_certified"] = not outside
    report["inputs"] = run_inputs(args, robot, [controller])
    report["inputs"]["hardware"] = hardware_inputs(args, hardware)
    report["inputs"]["run"]["engine"] = args.engine
    report["inputs"]["run"]["slope_deg"] = args.slope
    report["inputs"]["run"]["push"] = None if args.push is None else asdict(args.push)
    report["engine"] = traj.meta["engine"]
    if out is not None:
        report["out"] = str(out)
        fig = plot_transient([traj], title=f"{controller.name} from {args.pitch0:g} deg")
        write_run_files(out, OUTPUT_FILES, traj, fig, report, dpi=120)
    if args.json:
        print_json(report)
        return 0
    print(f"{controller.name}: {traj.message}")
    if outside:
        print(
            f"  note: the start is outside the certified region (theta_tilde = "
            f"{gains['theta_tilde_deg']:.4g} deg, certified tilt "
            f"{gains['certified_tilt_deg']:.4g} deg): convergence is not guaranteed"
        )
    for key, value in gains.items():
        print(f"  {key:<28} {display(value)}")
    for key, label in SUMMARY_LABELS.items():
        value = metrics[key]
        if isinstance(value, bool) or value is None:
            text = {True: "yes", False: "no", None: "unknown"}[value]
        elif isinstance(value, float) and math.isnan(value):
            text = "not settled" if key.startswith("settling") else "none"
        else:
            text = f"{value:.4g}"
        print(f"  {label:<28} {text}")
    if out is not None:
        print(f"wrote {out}/trajectory.csv, trajectory.npz, metrics.json, figure.png")
    return 0
