"""``twr simulate --model 3d``: one run of the turning robot (twr.sim.turning) tracking a speed
and a yaw-rate reference, or the profile of a reference file, under the turning LFB law or LQR;
the options the planar model has and the 3-D one does not read are refused by name."""

from __future__ import annotations

import math

from twr.analysis.turning import run_summary
from twr.cli.common import CliError, display, number, output_folder, print_json, robot_from_args
from twr.cli.controller_options import (
    check_controller_options,
    lfb_from_args,
    lqr_weights_from_args,
)
from twr.controllers.lqr import NoLqrGain
from twr.controllers.lqr_turning import LQRTurningController
from twr.design import default_yaw_gain, lfb_turning
from twr.figures.plotting import figure_png
from twr.figures.turning_plots import plot_turning_run
from twr.hardware.contact_turning import liftoff_turn_rate
from twr.plants.turning import FULL_STATE_SIZE, THETA, THETADOT, S, V
from twr.sim.references import YAW_RATE_LIMIT, ConstantReference, load_profile
from twr.sim.turning import simulate_turning
from twr.sim.turning_loop import TurningLoop
from twr.util.outputs import check_output_folder, command_output
from twr.util.provenance import provenance
from twr.util.serialise import write_atomic, write_json

__all__ = [
    "MODELS",
    "add_turning_options",
    "check_planar_options",
    "turning_controller",
    "run_turning",
    "write_run_files",
]

#: The models of ``twr simulate --model``.
MODELS = ("planar", "3d")
#: Options of the planar model the 3-D one does not read (argparse destination: its default).
PLANAR_ONLY = {
    "control_period": None,
    "noise": None,
    "delay": 0,
    "motor": None,
    "sensors": None,
    "estimator": None,
    "variant": None,
    "push": None,
    "slope": 0.0,
}
#: Options of the 3-D model only.
TURNING_ONLY = ("yaw_rate_ref", "ref_file")


def _typed(name: str) -> str:
    return "--" + name.replace("_", "-")


def add_turning_options(p) -> None:
    """Add --model, --yaw-rate-ref and --ref-file to the parser ``p``."""
    p.add_argument(
        "--model",
        choices=MODELS,
        default="planar",
        help="planar: the robot on a line (default); 3d: the turning robot on the floor, its "
        "motors between body and wheels (docs/turning.md)",
    )
    p.add_argument(
        "--yaw-rate-ref",
        type=number(-YAW_RATE_LIMIT, YAW_RATE_LIMIT, unit="rad/s"),
        default=None,
        metavar="W",
        help="yaw-rate reference of --model 3d, rad/s, + to the left (default 0), below the "
        "inner wheel's lift-off rate at --speed-ref",
    )
    p.add_argument(
        "--ref-file",
        metavar="FILE",
        default=None,
        help="speed and yaw-rate profile of --model 3d instead of --speed-ref/--yaw-rate-ref: "
        "CSV with the header t_s,speed_m_s,yaw_rate_rad_s or TOML with a [profile] table of "
        "those arrays (linear between rows, held after the last)",
    )


def check_planar_options(args) -> None:
    """Refuse the 3-D model's options with --model planar, and ask for its required ones."""
    given = [_typed(n) for n in TURNING_ONLY if getattr(args, n, None) is not None]
    if given:
        raise CliError(f"{', '.join(given)} {'is' if len(given) == 1 else 'are'} for --model 3d")
    if args.controller is None:
        raise CliError("--controller is required with --model planar (lfb or lqr)")
    if args.pitch0 is None:
        raise CliError("--pitch0 is required with --model planar (initial pitch, degrees)")


def _check_turning_options(args) -> None:
    given = [
        _typed(n) for n, default in PLANAR_ONLY.items() if getattr(args, n, default) != default
    ]
    if given:
        raise CliError(
            f"{', '.join(given)} {'is' if len(given) == 1 else 'are'} for --model planar; the 3-D "
            "model runs the continuous law with ideal torque"
        )
    if args.plant == "paper":
        raise CliError(
            "--plant paper has no 3-D model: the turning robot has its motors between "
            "body and wheels (give no --plant, or --plant reaction)"
        )
    if args.engine == "c":
        raise CliError("--engine c runs the planar model; --model 3d runs on the numpy engine")


def write_run_files(out, output_files, traj, fig, report: dict, dpi: int = 110) -> None:
    """The output set of ``twr simulate --out``, written whole: the trajectory (CSV, NPZ), the
    figure and metrics.json (the report without its ``out``)."""
    with command_output(out, "simulate", output_files) as staging:  # one set, or none
        traj.to_csv(staging / "trajectory.csv")
        traj.to_npz(staging / "trajectory.npz")
        write_atomic(staging / "figure.png", figure_png(fig, dpi=dpi))
        write_json(staging / "metrics.json", {k: v for k, v in report.items() if k != "out"})


def turning_controller(robot, args):
    """The turning LFB law (the reaction law of the LFB options, with the default yaw loop) or
    the turning LQR (--q on the planar three, the default yaw-rate weight, R = 2 --r per
    wheel) of the parsed options for ``robot``."""
    params = robot.params
    params.require_turning("twr simulate --model 3d")
    if args.controller == "lfb":
        planar = lfb_from_args(robot.on("reaction"), args)
        return lfb_turning(params, gains=planar.gains, yaw_gain=default_yaw_gain(params))
    q, r = lqr_weights_from_args(params, args)
    try:
        return LQRTurningController.lqr(params, (*q, params.time_scale**2), 2.0 * r)
    except NoLqrGain as exc:
        q_text = ",".join(f"{v:g}" for v in exc.q[:3])
        raise CliError(f"--q {q_text} and --r {exc.r / 2:g} {exc.REASON}{exc.why}") from None


def _reference(args, params):
    if args.ref_file is not None:
        if args.speed_ref != 0.0 or args.yaw_rate_ref is not None:
            raise CliError("--ref-file gives both references: drop --speed-ref and --yaw-rate-ref")
        profile = load_profile(args.ref_file)
        profile.check(params)
        return profile
    yaw_rate = 0.0 if args.yaw_rate_ref is None else args.yaw_rate_ref
    limit = liftoff_turn_rate(params, args.speed_ref)
    if not abs(yaw_rate) < limit:
        raise CliError(
            f"--yaw-rate-ref must be in (-{limit:.6g}, {limit:.6g}) rad/s at --speed-ref "
            f"{args.speed_ref:g}: the inner wheel lifts off at {limit:.6g} rad/s; got {yaw_rate:g}"
        )
    return ConstantReference(args.speed_ref, yaw_rate)


def _start(args):
    state = [0.0] * FULL_STATE_SIZE
    state[S], state[V] = getattr(args, "x0", 0.0), args.speed0
    state[THETA] = math.radians(args.pitch0 or 0.0)
    state[THETADOT] = math.radians(args.pitch_rate0)
    return state


def _certified(controller, state, reference):
    """Whether the start lies in the LFB's certified set for a constant reference (None for
    the LQR, a profile, or a robot the certificate does not cover)."""
    if not hasattr(controller, "in_region") or not isinstance(reference, ConstantReference):
        return None
    try:
        return bool(controller.in_region(state, reference.speed, reference.yaw_rate))
    except ValueError:
        return None


def run_turning(args, output_files) -> int:
    """The run of ``twr simulate --model 3d``: printed, or JSON, and the files of --out."""
    _check_turning_options(args)
    out = None if args.out is None else output_folder(args.out)
    if out is not None:
        check_output_folder(out, "simulate", output_files)
    args.controller = args.controller or "lfb"
    check_controller_options(args)
    robot = robot_from_args(args)
    params = robot.params
    controller = turning_controller(robot, args)
    reference = _reference(args, params)
    state0 = _start(args)
    spec = TurningLoop(
        params=params,
        controller=controller,
        t_final=args.t_final,
        dt=args.dt,
        reference=reference,
        torque_limit=args.torque_limit,
        record_every=args.record_every,
    )
    traj = simulate_turning(spec, state0, method=args.method).until_end()
    summary = run_summary(traj)
    certified = _certified(controller, state0, reference)
    report = {
        "model": "3d",
        "controller": controller.name,
        "plant": "turning",
        "gains": controller.describe(),
        **summary,
        "start_certified": certified,
    }
    report["inputs"] = provenance(
        getattr(args, "argv", None),
        robot=params.to_dict(turning=True),
        controllers={controller.name: controller.describe()},
        initial_state={
            "s_m": state0[S],
            "speed_m_s": args.speed0,
            "pitch_deg": args.pitch0 or 0.0,
            "pitch_rate_deg_s": args.pitch_rate0,
        },
        run={
            "model": "3d",
            "t_final_s": args.t_final,
            "dt_s": args.dt,
            "record_every": args.record_every,
            "reference": reference.describe(),
            "torque_limit_per_wheel_Nm": args.torque_limit,
            "method": args.method,
        },
    )
    if out is not None:
        report["out"] = str(out)
        fig = plot_turning_run(traj, title=f"{controller.name}, 3-D model")
        write_run_files(out, output_files, traj, fig, report)
    if args.json:
        print_json(report)
        return 0
    print(f"{controller.name} (3-D model): {traj.message}")
    if certified is False:
        print("  note: the start is outside the certified region: convergence is not guaranteed")
    for key, value in summary.items():
        if key in ("status", "message"):
            continue
        if isinstance(value, dict):
            value = ", ".join(f"{k} {display(v)}" for k, v in value.items())
        print(f"  {key:<28} {display(value)}")
    if out is not None:
        print(f"wrote {out}/trajectory.csv, trajectory.npz, metrics.json, figure.png")
    return 0
