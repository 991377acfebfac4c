"""``twr export-c``: a self-contained C folder for firmware: the controller sources of
libtwr, a generated header with the robot parameters and gains at full precision (and the
command that made it), and a short example control loop."""

from __future__ import annotations

import argparse
import math
import shlex

from twr.cli.common import (
    CliError,
    add_plant_option,
    add_robot_options,
    output_folder,
    robot_from_args,
)
from twr.cli.controller_options import (
    add_controller_option,
    add_lfb_options,
    add_lqr_options,
    check_controller_options,
    lfb_from_args,
    lqr_from_args,
    lqr_weights_from_args,
)
from twr.cli.hardware_options import (
    add_firmware_estimator_options,
    add_motor_option,
    firmware_estimator_command,
    firmware_estimator_files,
    motor_from_args,
)
from twr.cli.run_options import add_control_period, add_torque_limit
from twr.controllers import LQRController
from twr.design import DEFAULT_GAIN_PRESET
from twr.firmware.export import DEFAULT_TORQUE_LIMIT, EditedFiles, export_c

__all__ = ["register"]


def _gains(text: str):
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        values = []
    if len(values) not in (3, 4) or not all(math.isfinite(v) for v in values):
        raise argparse.ArgumentTypeError(
            f"must be 3 or 4 finite numbers K1,K2,K3[,K4]; got {text!r}"
        )
    return values


def register(sub) -> None:
    """Add the ``export-c`` command to the subparsers ``sub``."""
    p = sub.add_parser(
        "export-c",
        help="write the controller as a self-contained C folder",
        description="Write the LFB or LQR law for firmware: libtwr's controller "
        "sources, a generated twr_config.h with the parameters and gains at "
        "full precision, and an example control loop. With --plant reaction the LFB is "
        "the law re-derived for the reaction plant (docs/reaction-plant.md) and the LQR is "
        "designed on that plant.",
    )
    add_controller_option(p)
    add_robot_options(p)
    add_plant_option(p)
    add_lfb_options(p)
    add_lqr_options(p)
    p.add_argument(
        "--K",
        type=_gains,
        metavar="K1,K2,K3[,K4]",
        default=None,
        help="explicit linear gains (N m per m/s, rad, rad/s; with a fourth, the "
        "first is per m of position) instead of --q/--r",
    )
    g = p.add_argument_group("what twr_config.h records of the board loop (twr sil reads it)")
    add_control_period(g, "period at which the board calls the control step, s")
    add_torque_limit(
        g, f"total wheel-torque limit example.c applies, N m (default {DEFAULT_TORQUE_LIMIT:g})"
    )
    add_motor_option(g, "record the motors: a motor preset, or without a name the robot's own")
    add_firmware_estimator_options(g)
    p.add_argument("--out", metavar="DIR", required=True, help="folder to write")
    p.add_argument(
        "--force",
        action="store_true",
        help="overwrite files of --out that were edited since the last export",
    )
    p.set_defaults(run=run)


def _command(args, robot) -> str:
    """The export command that reproduces this configuration (canonical option order)."""
    parts = ["twr", "export-c", "--controller", args.controller]
    parts += ["--file", args.file] if args.file else ["--preset", args.preset or "paper"]
    if args.plant:
        parts += ["--plant", args.plant]
    if args.controller == "lfb":
        parts += ["--gains", args.gains or DEFAULT_GAIN_PRESET]
        parts += ["--variant", args.variant or "corrected"]
        for name in ("theta_tilde", "k1", "kd", "kv", "kw"):
            value = getattr(args, name)
            if value is not None:
                parts += ["--" + name.replace("_", "-"), repr(value)]
    elif args.K is not None:
        parts += ["--K=" + ",".join(repr(k) for k in args.K)]
    else:
        q, r = lqr_weights_from_args(robot.params, args)
        parts += ["--q", ",".join(repr(x) for x in q), "--r", repr(r)]
    for name in ("control_period", "torque_limit", "motor", "estimator"):
        if getattr(args, name) is not None:
            parts += ["--" + name.replace("_", "-"), str(getattr(args, name))]
    parts += firmware_estimator_command(args)
    parts += ["--out", args.out]
    return " ".join(shlex.quote(p) for p in parts)


def run(args) -> int:
    out = output_folder(args.out)
    robot = robot_from_args(args)
    params = robot.params
    check_controller_options(args, lqr_only=("q", "r", "K"))
    if args.controller == "lfb":  # the law derived for the robot's plant
        controller = lfb_from_args(robot, args)
    elif args.K is not None:
        if args.q is not None or args.r is not None:
            raise CliError("give --K or --q/--r, not both")
        controller = LQRController(params, args.K, include_position=len(args.K) == 4)
    else:
        controller = lqr_from_args(robot, args)
    command = _command(args, robot)
    try:
        written = export_c(
            params,
            controller,
            out,
            command,
            force=args.force,
            control_period=args.control_period,
            torque_limit=args.torque_limit,
            motor=motor_from_args(args, robot),
            extra=firmware_estimator_files(args, robot, command),
            plant=robot.plant,
        )
    except EditedFiles as exc:
        raise CliError(
            f"--out {exc.out}: {', '.join(exc.names)} changed since twr export-c wrote them "
            "(or not written by it); they are kept: give --force to overwrite them"
        ) from None
    except FileNotFoundError as exc:
        raise CliError(str(exc)) from None
    print(f"wrote {len(written)} files to {args.out} ({controller.name})")
    return 0
