"""Command-line options that choose the controller: LFB gain presets and overrides, LQR
weights or the controller of ``--controller``, each designed for the robot of
:func:`.common.robot_from_args` on its plant (``--plant`` or the robot's)."""

from __future__ import annotations

import argparse
import math

from twr.cli.common import CliError, number
from twr.controllers import LFBGains, LQRController
from twr.controllers.lqr import NoLqrGain
from twr.design import (
    DEFAULT_GAIN_PRESET,
    DEFAULT_REACTION_THETA_TILDE_DEG,
    DEFAULT_THETA_TILDE_DEG,
    GAIN_PRESETS,
    lfb_gains,
    lfb_law,
    lqr_default_weights,
)
from twr.params import RobotParams
from twr.robot import Robot

__all__ = [
    "add_controller_option",
    "add_lfb_options",
    "lfb_from_args",
    "add_lqr_options",
    "lqr_weights_from_args",
    "lqr_from_args",
    "controller_from_args",
    "check_controller_options",
    "start_outside_certified_tilt",
]

#: The options (argparse destinations) that only one controller reads.
LFB_ONLY = ("gains", "theta_tilde", "k1", "kd", "kv", "kw", "variant")
LQR_ONLY = ("q", "r")


def add_controller_option(
    parser: argparse.ArgumentParser,
    default: str | None = None,
    help: str = "the law",
    *,
    required: bool | None = None,
) -> None:
    """Add --controller lfb|lqr to ``parser``: required (the law is always named) unless the
    command has a ``default`` law or says ``required=False`` (it checks the option itself)."""
    parser.add_argument(
        "--controller",
        choices=("lfb", "lqr"),
        required=default is None if required is None else required,
        default=default,
        help=help,
    )


def add_lfb_options(parser: argparse.ArgumentParser) -> None:
    """Add the LFB gain options to ``parser``."""
    g = parser.add_argument_group(
        f"LFB gains (default: --gains {DEFAULT_GAIN_PRESET}, theta_tilde = "
        f"{DEFAULT_THETA_TILDE_DEG:g} deg; on the reaction plant "
        f"{DEFAULT_REACTION_THETA_TILDE_DEG:g} deg)"
    )
    g.add_argument(
        "--gains",
        choices=GAIN_PRESETS,
        default=None,  # None: not typed (an error with --controller lqr), the default preset
        help="paper: kv = 1, kw = 1/(1+a)^2 and the best kd under that scaling; "
        "designed: the fastest linear modes for the certified tilt (twr.design)",
    )
    g.add_argument(
        "--theta-tilde",
        type=number(0, 180, unit="deg"),
        metavar="DEG",
        help="certified tilt of the preset gains, degrees: in (0, 90) on the paper plant, "
        "above about 2 on the reaction plant (the robot's range is in the error)",
    )
    g.add_argument(
        "--k1",
        type=number(0, math.inf),
        help="k1 (overrides the preset): > 1 on the paper plant, above the robot's k1_min < 1 "
        "(V0 positive definite) on the reaction plant",
    )
    g.add_argument("--kd", type=number(0, math.inf), help="kd > 0 (overrides the preset)")
    g.add_argument("--kv", type=number(0, math.inf), help="kv > 0 (overrides the preset)")
    g.add_argument("--kw", type=number(0, math.inf), help="kw > 0 (overrides the preset)")
    g.add_argument(
        "--variant",
        choices=("corrected", "printed"),
        default=None,  # None: not typed, the corrected law
        help="the corrected law (default) or the law as printed in the paper",
    )


def lfb_from_args(robot: Robot, args):
    """The LFB controller of the parsed gain options for ``robot``: the law derived for its
    plant (:func:`twr.design.lfb_law`)."""
    params, plant = robot.params, robot.plant.name
    tt = math.radians(args.theta_tilde) if args.theta_tilde is not None else None
    if args.k1 is not None and tt is not None:
        raise CliError("give --k1 or --theta-tilde, not both")
    try:
        law = lfb_law(plant)
    except ValueError as exc:
        raise CliError(str(exc)) from None
    if len(law.presets) == 1 or len(law.variants) == 1:
        only = next(iter(law.presets))
        if (args.gains or only) != only or (args.variant or "corrected") != "corrected":
            raise CliError(f"on the {plant} plant the LFB law has --gains {only} only")
    preset = args.gains or DEFAULT_GAIN_PRESET
    if args.k1 is not None:
        try:
            base = law.gains_for_k1(params, preset, args.k1)
        except ValueError as exc:
            raise CliError(f"--{exc}") from None
    else:
        base = lfb_gains(params, preset, tt, plant)
    gains = LFBGains(
        k1=base.k1,
        kd=args.kd if args.kd is not None else base.kd,
        kv=args.kv if args.kv is not None else base.kv,
        kw=args.kw if args.kw is not None else base.kw,
    )
    return law.build(params, gains, args.variant or "corrected")


def _triple(text: str):
    parts = text.split(",")
    try:
        values = [float(p) for p in parts]
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"must be three numbers Q1,Q2,Q3 >= 0; got {text!r}"
        ) from None
    if len(values) != 3 or not all(math.isfinite(v) and v >= 0 for v in values):
        raise argparse.ArgumentTypeError(f"must be three numbers Q1,Q2,Q3 >= 0; got {text!r}")
    return tuple(values)


def add_lqr_options(parser: argparse.ArgumentParser) -> None:
    """Add the LQR weight options (--q, --r) to ``parser``."""
    g = parser.add_argument_group("LQR weights on (xdot - xdot_ref, theta, thetadot)")
    g.add_argument(
        "--q",
        type=_triple,
        default=None,
        metavar="Q1,Q2,Q3",
        help="diagonal of Q in (m/s)^-2, rad^-2, (rad/s)^-2 (default: "
        "twr.design.lqr_default_weights of the robot)",
    )
    g.add_argument(
        "--r",
        type=number(0, math.inf, unit="1/(N m)^2"),
        default=None,
        help="torque weight R > 0 (default: twr.design.lqr_default_weights of the robot)",
    )


def lqr_weights_from_args(params: RobotParams, args):
    """(diagonal of Q, R) of --q/--r, each defaulting to the robot's default weights."""
    q, r = lqr_default_weights(params)
    return (q if args.q is None else args.q), (r if args.r is None else args.r)


def lqr_from_args(robot: Robot, args) -> LQRController:
    """The LQR controller of the parsed weights for ``robot``, on its plant's linearisation."""
    q, r = lqr_weights_from_args(robot.params, args)
    try:
        return LQRController.lqr(robot.params, q=q, r=r, plant=robot.plant)
    except NoLqrGain as exc:
        q_text = ",".join(f"{v:g}" for v in exc.q)
        raise CliError(f"--q {q_text} and --r {exc.r:g} {exc.REASON}{exc.why}") from None


def _typed(names) -> str:
    return ", ".join("--" + n.replace("_", "-") for n in names)


def check_controller_options(args, lqr_only=LQR_ONLY) -> None:
    """Refuse options of the controller that was not chosen (``--controller lqr --k1 4``):
    they would be ignored silently. ``lqr_only`` lists the LQR options of the command."""
    other, unread = ("lqr", lqr_only) if args.controller == "lfb" else ("lfb", LFB_ONLY)
    given = [n for n in unread if getattr(args, n, None) is not None]
    if given:
        raise CliError(
            f"{_typed(given)} {'is' if len(given) == 1 else 'are'} for --controller {other}, "
            f"not --controller {args.controller}"
        )


def start_outside_certified_tilt(controller, state, speed_ref: float = 0.0) -> bool:
    """Whether an LFB start lies outside the law's certified region Omega_1 (False for a
    controller without one)."""
    in_region = getattr(controller, "in_region", None)
    return in_region is not None and not bool(in_region(state, speed_ref))


def controller_from_args(robot: Robot, args):
    """The LFB or LQR controller of the parsed options for ``robot`` (options of the other
    one refused)."""
    check_controller_options(args)
    return lfb_from_args(robot, args) if args.controller == "lfb" else lqr_from_args(robot, args)
