"""``twr contact``: the friction coefficient any controller needs to turn the robot back from a
tilt at rest (twr.hardware.contact.mu_lower_bound), for the paper's plant or the reaction plant."""

from __future__ import annotations

import math

from twr.cli.common import add_plant_option, add_robot_options, number, print_json, robot_from_args
from twr.hardware.contact import mu_lower_bound
from twr.plants import model


def register(sub) -> None:
    p = sub.add_parser(
        "contact",
        help="friction needed to recover from a tilt at rest (any controller)",
        description="Lower bound on the wheel-floor friction coefficient mu with which any "
        "controller can turn the robot back from --pitch0 at rest, from the no-slip "
        "equations: at the largest tilt the pitch rate is 0 and the pitch acceleration <= 0.",
    )
    add_robot_options(p)
    add_plant_option(p)
    p.add_argument(
        "--pitch0",
        type=number(-90, 90, unit="deg"),
        required=True,
        metavar="DEG",
        help="initial tilt at rest, degrees, in (-90, 90)",
    )
    p.add_argument("--json", action="store_true", help="print JSON for scripts")
    p.set_defaults(run=run)


def run(args) -> int:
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
