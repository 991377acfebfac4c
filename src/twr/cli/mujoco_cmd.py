"""``twr mujoco``: the closed loop in MuJoCo (twr.mujoco_sim), with wheel-floor friction."""

from __future__ import annotations

import math

from ..controllers import LFBController, LQRController, lfb_reaction
from ..design import DEFAULT_THETA_TILDE_DEG, design_lfb
from ..plants import PLANT_NAMES
from .common import CliError, add_robot_options, number, print_json, robot_from_args
from .controller_options import add_lqr_options, check_controller_options, lqr_weights_from_args
from .run_options import add_start_options

#: Default certified tilt of the reaction plant's LFB gains, degrees (k1 = 1.21 certifies 90).
REACTION_THETA_TILDE_DEG = 89.0


def register(sub) -> None:
    p = sub.add_parser(
        "mujoco",
        help="run the closed loop in MuJoCo, with wheel-floor friction",
        description="Simulate the robot in MuJoCo (body on slides in x and z and a pitch "
        "hinge, wheels with torque motors, Coulomb friction mu on the floor) under the LFB "
        "or LQR law designed for the chosen plant. Needs the mujoco package.",
    )
    add_robot_options(p)
    p.add_argument(
        "--plant",
        choices=PLANT_NAMES,
        default="reaction",
        help="reaction: the motors push back on the body (default; MuJoCo's own physics); "
        "paper: that reaction cancelled, as in eqs. 1-2",
    )
    p.add_argument("--controller", choices=("lfb", "lqr"), default="lfb", help="the law")
    p.add_argument(
        "--mu",
        type=number(0, 100, unit="", high_open=False),
        required=True,
        help="wheel-floor friction coefficient, in (0, 100]",
    )
    p.add_argument(
        "--theta-tilde",
        type=number(0, 180, unit="deg"),
        metavar="DEG",
        help="certified tilt of the LFB gains, degrees (default "
        f"{DEFAULT_THETA_TILDE_DEG:g} on the paper plant, {REACTION_THETA_TILDE_DEG:g} on the "
        "reaction plant)",
    )
    add_lqr_options(p)
    add_start_options(p, pitch_required=True, pitch_help="initial pitch, degrees")
    p.add_argument(
        "--t-final",
        type=number(0, 600, unit="s", high_open=False),
        default=5.0,
        metavar="S",
        help="duration, s (default 5)",
    )
    p.add_argument(
        "--speed-from",
        choices=("true", "encoder"),
        default="true",
        help="speed the law sees: true axle speed, or wheel encoder speed (differs in slip)",
    )
    p.add_argument("--json", action="store_true", help="print JSON for scripts")
    p.set_defaults(run=run)


def _controller(params, args):
    if args.controller == "lqr":
        q, r = lqr_weights_from_args(params, args)
        return LQRController.lqr(params, q=q, r=r, plant=args.plant)
    if args.plant == "reaction":
        deg = args.theta_tilde if args.theta_tilde is not None else REACTION_THETA_TILDE_DEG
        gains = lfb_reaction.design_lfb_reaction(params, math.radians(deg))
        return lfb_reaction.LFBReactionController(params, gains)
    deg = args.theta_tilde if args.theta_tilde is not None else DEFAULT_THETA_TILDE_DEG
    if deg >= 90.0:
        raise CliError("--theta-tilde must be below 90 degrees on the paper plant")
    return LFBController(params, design_lfb(params, math.radians(deg)))


def run(args) -> int:
    try:
        from .. import mujoco_sim
    except ImportError:
        raise CliError("twr mujoco needs the mujoco package (pip install mujoco)") from None
    check_controller_options(args)  # --theta-tilde with lqr, --q/--r with lfb
    params = robot_from_args(args)
    ctrl = _controller(params, args)
    state0 = [0.0, args.speed0, math.radians(args.pitch0), math.radians(args.pitch_rate0)]
    result = mujoco_sim.run(
        params,
        plant=args.plant,
        mu=args.mu,
        initial_state=state0,
        t_final=args.t_final,
        controller=ctrl,
        speed_ref=args.speed_ref,
        speed_from=args.speed_from,
    )
    out = {"plant": args.plant, "controller": ctrl.name, "mu": args.mu, **result.summary}
    if args.json:
        print_json(out)
        return 0
    print(
        f"{ctrl.name} on the {args.plant} plant in MuJoCo, mu = {args.mu:g}, from "
        f"{args.pitch0:g} deg: {out['status']}, recovered: {out['recovered']}, "
        f"final pitch {out['final_pitch_deg']:.3g} deg, max slip {out['max_slip_m']:.3g} m, "
        f"peak friction demand {out['peak_friction_demand']:.3g}"
        + (f" ({out['message']})" if "message" in out else "")
    )
    return 0
