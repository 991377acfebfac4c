"""``twr params``: show the robot parameters and the derived groups of the normalisation."""

from __future__ import annotations

from twr.cli.common import add_robot_options, print_json, robot_from_args
from twr.params import RobotParams


def register(sub) -> None:
    p = sub.add_parser(
        "params",
        help="show robot parameters and derived groups",
        description="Show the robot parameters (SI) and the derived groups a, "
        "delta, b and the time, speed and torque scales of the normalisation; the turning "
        "model's d, Ixx, Izz, Iwd where the robot has them (docs/turning.md).",
    )
    add_robot_options(p)
    p.add_argument("--json", action="store_true", help="print JSON for scripts")
    p.set_defaults(run=run)


def run(args) -> int:
    params = robot_from_args(args).params
    if args.json:
        turning = params.turning_values()
        print_json({"params": params.to_dict(), "turning": turning, **params.derived()})
        return 0
    specs = RobotParams.field_specs(turning=True)
    print("parameter   value        unit     meaning")
    for name, value in params.to_dict().items():
        print(f"{name:<10}  {value:<11.6g}  {specs[name]['unit']:<7}  {specs[name]['doc']}")
    given = {k: v for k, v in params.turning_values().items() if v is not None}
    if given:
        print()
        print("turning     value        unit     meaning (the 3-D model only, docs/turning.md)")
        for name, value in given.items():
            print(f"{name:<10}  {value:<11.6g}  {specs[name]['unit']:<7}  {specs[name]['doc']}")
    print()
    labels = {
        "a": ("", "Ip / (M l^2)"),
        "delta": ("", "m / M"),
        "b": ("", "I / (M r^2)"),
        "time_scale_s": ("s", "sqrt(l / g), seconds per normalised time unit"),
        "speed_scale_m_s": ("m/s", "sqrt(g l), speed per normalised speed unit"),
        "torque_scale_Nm": ("N m", "M g r, torque per normalised input unit"),
    }
    print("derived           value        unit     meaning")
    for key, value in params.derived().items():
        unit, meaning = labels[key]
        print(f"{key:<16}  {value:<11.6g}  {unit:<7}  {meaning}")
    return 0
