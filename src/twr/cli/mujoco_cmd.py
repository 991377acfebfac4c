"""``twr mujoco``: the closed loop in MuJoCo (twr.sim.mujoco), with wheel-floor friction."""

from __future__ import annotations

import math
import sys

from twr.cli.common import (
    CliError,
    add_plant_option,
    add_robot_options,
    number,
    print_json,
    robot_from_args,
)
from twr.cli.controller_options import (
    add_controller_option,
    add_lfb_options,
    add_lqr_options,
    controller_from_args,
)
from twr.cli.run_options import add_start_options, add_t_final


def register(sub) -> None:
    p = sub.add_parser(
        "mujoco",
        help="run the closed loop in MuJoCo, with wheel-floor friction",
        description="Simulate the robot in MuJoCo (body on slides in x and z and a pitch "
        "hinge, wheels with torque motors, Coulomb friction mu on the floor) under the LFB "
        "or LQR law designed for the chosen plant. Needs the mujoco package.",
    )
    add_robot_options(p)
    add_plant_option(p)  # reaction is MuJoCo's own physics; paper cancels the reaction
    add_controller_option(p)
    p.add_argument(
        "--mu",
        type=number(0, 100, unit="", high_open=False),
        required=True,
        help="wheel-floor friction coefficient, in (0, 100]",
    )
    add_lfb_options(p)
    add_lqr_options(p)
    add_start_options(p, pitch_required=True, pitch_help="initial pitch, degrees")
    add_t_final(p, 5.0)
    p.add_argument(
        "--speed-from",
        choices=("true", "encoder"),
        default="true",
        help="speed the law sees: true axle speed, or wheel encoder speed (differs in slip)",
    )
    p.add_argument("--json", action="store_true", help="print JSON for scripts")
    p.set_defaults(run=run)


def run(args) -> int:
    try:
        from twr.sim import mujoco as mujoco_sim
    except ImportError:
        raise CliError("twr mujoco needs the mujoco package (pip install mujoco)") from None
    robot = robot_from_args(args)
    params, plant = robot.params, robot.plant
    ctrl = controller_from_args(robot, args)  # the other law's options refused
    state0 = [0.0, args.speed0, math.radians(args.pitch0), math.radians(args.pitch_rate0)]
    result = mujoco_sim.run(
        params,
        plant=plant,
        mu=args.mu,
        initial_state=state0,
        t_final=args.t_final,
        controller=ctrl,
        speed_ref=args.speed_ref,
        speed_from=args.speed_from,
    )
    out = {"plant": plant.name, "controller": ctrl.name, "mu": args.mu, **result.summary}
    code = _exit_code(out)
    if args.json:
        print_json(out)
        return code
    print(
        f"{ctrl.name} on the {plant.name} plant in MuJoCo, mu = {args.mu:g}, from "
        f"{args.pitch0:g} deg: {out['status']}, recovered: {out['recovered']}, "
        f"final pitch {out['final_pitch_deg']:.3g} deg, max slip {out['max_slip_m']:.3g} m, "
        f"peak friction demand {out['peak_friction_demand']:.3g}"
        + (f" ({out['message']})" if "message" in out else "")
    )
    return code


def _exit_code(out: dict) -> int:
    """1 when MuJoCo's integration diverged (it reset its state: what was simulated is not a
    run of the robot, neither a fall nor a recovery), with one line saying so; else 0."""
    if out["status"] != "diverged":
        return 0
    print(
        f"twr mujoco: MuJoCo's integration diverged, so this is not a result: "
        f"{out.get('message', 'MuJoCo reset the state')}",
        file=sys.stderr,
    )
    return 1
