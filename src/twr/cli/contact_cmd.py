"""``twr contact``: the friction coefficient any controller needs to turn the robot back from a
tilt at rest (twr.hardware.contact.mu_lower_bound), for the paper's plant or the reaction plant;
with ``--speed V --yaw-rate W`` the steady turn of the turning plant instead (each wheel's normal
force, the traction and side friction it needs, the inner wheel's lift-off rate:
twr.hardware.contact_turning.steady_turn)."""

from __future__ import annotations

import math

from twr.cli.common import (
    CliError,
    add_plant_option,
    add_robot_options,
    number,
    print_json,
    robot_from_args,
)
from twr.hardware.contact import mu_lower_bound
from twr.hardware.contact_turning import liftoff_turn_rate, steady_turn
from twr.plants import model

#: The range of --speed (m/s) and --yaw-rate (rad/s); a turn also stays below the lift-off rate.
SPEED_LIMIT, YAW_RATE_LIMIT = 50.0, 100.0


def register(sub) -> None:
    p = sub.add_parser(
        "contact",
        help="friction needed to recover from a tilt at rest (any controller)",
        description="Lower bound on the wheel-floor friction coefficient mu with which any "
        "controller can turn the robot back from --pitch0 at rest, from the no-slip "
        "equations: at the largest tilt the pitch rate is 0 and the pitch acceleration <= 0. "
        "With --speed and --yaw-rate instead: the steady turn of the 3-D model (docs/turning.md): "
        "each wheel's normal force, the traction and side friction it needs, the pitch, and the "
        "turn rate at which the inner wheel lifts off.",
    )
    add_robot_options(p)
    add_plant_option(p)
    p.add_argument(
        "--pitch0",
        type=number(-90, 90, unit="deg"),
        default=None,
        metavar="DEG",
        help="initial tilt at rest, degrees, in (-90, 90) (the friction bound; required "
        "unless --yaw-rate is given)",
    )
    p.add_argument(
        "--speed",
        type=number(-SPEED_LIMIT, SPEED_LIMIT, unit="m/s"),
        default=None,
        metavar="V",
        help=f"forward speed of a steady turn, m/s, in (-{SPEED_LIMIT:g}, {SPEED_LIMIT:g}) "
        "(with --yaw-rate)",
    )
    p.add_argument(
        "--yaw-rate",
        type=number(-YAW_RATE_LIMIT, YAW_RATE_LIMIT, unit="rad/s"),
        default=None,
        metavar="W",
        help=f"yaw rate of a steady turn, rad/s, + to the left, in (-{YAW_RATE_LIMIT:g}, "
        f"{YAW_RATE_LIMIT:g}) and below the inner wheel's lift-off rate (with --speed)",
    )
    p.add_argument("--json", action="store_true", help="print JSON for scripts")
    p.set_defaults(run=run)


def run(args) -> int:
    if args.yaw_rate is not None or args.speed is not None:
        return run_turn(args)
    if args.pitch0 is None:
        raise CliError("give --pitch0 DEG (the friction bound) or --speed V --yaw-rate W (a turn)")
    robot = robot_from_args(args)
    params, plant = robot.params, robot.plant
    theta0 = math.radians(args.pitch0)
    out = {
        "plant": plant.name,
        "pitch0_deg": args.pitch0,
        "mu_lower_bound": mu_lower_bound(params, theta0, plant),
        "holding_torque_Nm": float(model.holding_torque(params, theta0, plant)),
    }
    if args.json:
        print_json(out)
        return 0
    print(
        f"{plant.name} plant, tilt {args.pitch0:g} deg at rest: any recovery needs "
        f"mu >= {out['mu_lower_bound']:.4g} (holding the body still takes "
        f"{out['holding_torque_Nm']:.4g} N m)"
    )
    return 0


def run_turn(args) -> int:
    """The steady turn of ``--speed`` and ``--yaw-rate`` on the turning plant."""
    if args.pitch0 is not None:
        raise CliError(
            "--pitch0 is the friction bound at rest; a turn takes --speed and --yaw-rate"
        )
    if args.speed is None or args.yaw_rate is None:
        raise CliError("a steady turn needs both --speed V (m/s) and --yaw-rate W (rad/s)")
    if args.plant == "paper":
        raise CliError(
            "--plant paper has no 3-D model: the turning plant has its motors between body and "
            "wheels (give no --plant, or --plant reaction)"
        )
    params = robot_from_args(args).params
    params.require_turning("twr contact --yaw-rate")
    limit = liftoff_turn_rate(params, args.speed)
    if not abs(args.yaw_rate) < limit:
        raise CliError(
            f"--yaw-rate must be in (-{limit:.6g}, {limit:.6g}) rad/s at --speed {args.speed:g}: "
            f"the inner wheel lifts off at {limit:.6g} rad/s; got {args.yaw_rate:g}"
        )
    turn = steady_turn(params, args.speed, args.yaw_rate)
    out = {"plant": "turning", **turn.to_dict(), "pitch_deg": math.degrees(turn.pitch_rad)}
    if args.json:
        print_json(out)
        return 0
    if args.speed == 0.0:
        radius = "at rest" if args.yaw_rate == 0.0 else "on the spot"
    else:
        radius = "straight on" if args.yaw_rate == 0.0 else f"radius {turn.radius_m:.4g} m"
    liftoff = f"the inner wheel lifts off at {turn.liftoff_turn_rate_rad_s:.4g} rad/s"
    if math.isinf(turn.liftoff_turn_rate_rad_s):
        liftoff = "no wheel lifts off on the spot (the centre of mass moves on no circle)"
    print(
        f"steady turn at {turn.speed_m_s:g} m/s and {turn.yaw_rate_rad_s:g} rad/s ({radius}), "
        f"pitch {out['pitch_deg']:.4g} deg: inner ({turn.inner_wheel}) wheel "
        f"{turn.normal_force_inner_N:.4g} N, outer {turn.normal_force_outer_N:.4g} N; side "
        f"friction needed mu >= {turn.side_friction_demand:.4g} (traction: inner "
        f"{turn.traction_demand_inner:.4g}, outer {turn.traction_demand_outer:.4g}); {liftoff}"
    )
    return 0
