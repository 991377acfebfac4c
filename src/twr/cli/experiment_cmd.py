"""``twr experiment NAME``: run one experiment of the paper alone and print its metrics."""

from __future__ import annotations

import re
import sys


def register(sub) -> None:
    from twr.experiments import NAMES

    p = sub.add_parser(
        "experiment",
        help="run one experiment of the paper",
        description="Run one experiment (its scenario file is package data under "
        "twr/experiments/scenarios/) and print its metrics as JSON; with --out, "
        "also cache the result and write its figures there.",
    )
    p.add_argument(
        "name",
        metavar="NAME",
        help="an id (case-insensitive) or its name: "
        + ", ".join(f"{i} ({n})" for i, n in NAMES.items()),
    )
    p.add_argument("--quick", action="store_true", help="shrunk grids and horizons")
    p.add_argument("--out", metavar="DIR", default=None, help="cache and figures directory")
    p.add_argument("--show-scenario", action="store_true", help="print the scenario and exit")
    p.add_argument(
        "--robot", metavar="ROBOT.toml", default=None,
        help="run on this robot (keys M, m, I, Ip, l, r, g; SI) instead of the scenario's",
    )  # fmt: skip
    p.add_argument(
        "--scenario", metavar="FILE.toml", default=None,
        help="entries overriding the experiment's scenario (same tables and keys)",
    )  # fmt: skip
    p.set_defaults(run=run)


#: The simulation keywords of the library and the [run] entries of a scenario that set them.
SCENARIO_KEYS = {
    "t_final": "run.t_final_s",
    "dt": "run.dt_s",
    "record_every": "run.record_every",
    "speed_ref": "run.speed_ref_m_s",
}


def _as_scenario(message: str, scenario) -> str:
    """A library message naming the scenario's entries (``run.dt_s``) instead of the
    keywords they became (``dt``), when a scenario file was given."""
    if scenario is None or message.startswith("scenario file "):  # it names it already
        return message
    for word, entry in SCENARIO_KEYS.items():
        message = re.sub(rf"(?<![\w.-]){word}(?![\w-])", entry, message)
    return f"scenario file {scenario}: {message}"


#: What --out holds (a folder of these only is a previous output of the command).
OUTPUT_NAMES = ("cache", "figures")


def _run(exp, args, out, robot):
    """The experiment's result (computed, or from the cache under ``out``)."""
    from twr.cli.common import CliError
    from twr.experiments import run_experiment

    try:
        result = run_experiment(
            exp.name, quick=args.quick, out=out, scenario_path=args.scenario, robot=robot
        )
    except ValueError as exc:  # in the words of the scenario file, which set those values
        raise CliError(_as_scenario(str(exc), args.scenario)) from None
    if result.meta.get("cache_note"):
        print(f"twr experiment: {result.meta['cache_note']}", file=sys.stderr)
    return result


def _robot_params(path, name: str, quick: bool, scenario_path):
    """The parameters of ``--robot`` (None without it). The experiment runs on its scenario's
    plant: a robot file that names another plant is refused, not silently run on that one."""
    if not path:
        return None
    from twr.cli.common import CliError
    from twr.experiments import load_scenario
    from twr.params import read_toml, robot_table
    from twr.robot import robot_from_data

    data, where = read_toml(path, "robot file"), f"robot file {path}"  # read once
    robot = robot_from_data(data, where)
    asked = robot_table(data, where).get("plant")
    plant = load_scenario(name, quick, path=scenario_path).get("robot", {}).get("plant", "paper")
    if asked is not None and asked != plant:
        raise CliError(
            f"--robot: {path} names plant = {asked!r} but experiment {name} runs on the "
            f"{plant!r} plant (its scenario's [robot] plant): give a scenario file with "
            f'[robot] plant = "{asked}", or remove the plant key from the robot file'
        )
    return robot.params


def run(args) -> int:
    from twr.cli.common import CliError, output_folder, print_json
    from twr.experiments import get, load_scenario
    from twr.figures.plotting import figure_png
    from twr.util.outputs import carry_over, check_output_folder, command_set, locked
    from twr.util.serialise import write_atomic

    try:
        exp = get(args.name)
    except ValueError as exc:
        raise CliError(f"NAME: {exc}") from None
    out = None if args.out is None else output_folder(args.out)
    robot = _robot_params(args.robot, exp.name, args.quick, args.scenario)
    if args.show_scenario:
        print_json(load_scenario(exp.name, args.quick, path=args.scenario, robot=robot))
        return 0
    if out is None:
        result = _run(exp, args, None, robot)
    else:  # one run per folder (a running reproduce holds it too), its own kind of folder
        check_output_folder(out, "experiment", OUTPUT_NAMES)
        with locked(out):
            result = _run(exp, args, out, robot)
            figures = [(name, figure_png(fig)) for name, fig, _ in exp.plot(result)]
            with command_set(out, "experiment", OUTPUT_NAMES) as staging:
                carry_over(out, staging, "figures")  # the figures of the other experiments
                (staging / "figures").mkdir(exist_ok=True)
                for name, png in figures:
                    write_atomic(staging / "figures" / name, png)
    print_json(
        {
            "name": exp.name,
            "title": exp.title,
            "paper": exp.paper,
            "seconds": result.meta.get("seconds"),
            "cached": result.meta.get("cached"),
            "metrics": result.metrics,
        }
    )
    return 0
