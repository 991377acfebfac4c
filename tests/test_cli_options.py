"""Each shared command-line option is defined in one place (one type, one range, one default
rule), and the commands that take --plant default to the robot's own plant alike."""

from __future__ import annotations

import ast
import json
import pathlib

import pytest

from test_cli import run_cli

CLI = pathlib.Path(__file__).resolve().parents[1] / "src" / "twr" / "cli"
SHARED = ("--plant", "--sensors", "--estimator", "--t-final", "--controller", "--theta-tilde")


def _definitions(flag: str) -> list[str]:
    """Where ``add_argument(flag, ...)`` is written in src/twr/cli."""
    found = []
    for path in sorted(CLI.glob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            if (
                isinstance(node, ast.Call)
                and getattr(node.func, "attr", None) == "add_argument"
                and node.args
                and isinstance(node.args[0], ast.Constant)
                and node.args[0].value == flag
            ):
                found.append(f"{path.name}:{node.lineno}")
    return found


#: Definitions of a shared flag with another meaning, each with its reason.
OTHER_MEANINGS = {
    # the arena's --controller names a plug-in file (FILE.py:Class, repeatable), as the issue
    # of the arena asks; the built-in laws are its --entrants
    "--controller": {"arena_cmd.py"},
}


@pytest.mark.parametrize("flag", SHARED)
def test_a_shared_option_is_defined_once(flag):
    other = OTHER_MEANINGS.get(flag, set())
    found = [d for d in _definitions(flag) if d.split(":")[0] not in other]
    assert len(found) == 1, found


def test_contact_takes_the_robots_plant_by_default(capsys, tmp_path):
    """A preset's plant is the paper's, a robot file without a plant key the reaction plant
    (twr contact defaulted to reaction for every robot)."""
    runs = {}
    robot = tmp_path / "robot.toml"
    robot.write_text('base = "paper"\n')
    for key, extra in {
        "preset": [],
        "paper": ["--plant", "paper"],
        "file": ["--file", str(robot)],
        "reaction": ["--plant", "reaction"],
    }.items():
        code, out, err = run_cli(capsys, "contact", "--pitch0", "60", *extra, "--json")
        assert code == 0, err
        runs[key] = json.loads(out)
    assert runs["preset"] == runs["paper"] and runs["preset"]["plant"] == "paper"
    assert runs["file"] == runs["reaction"] and runs["file"]["plant"] == "reaction"
    assert runs["paper"]["mu_lower_bound"] > runs["reaction"]["mu_lower_bound"]


def test_the_delay_option_takes_what_the_sensor_model_takes(capsys):
    """--delay's range is SensorModel's (one bound, not two that drift apart): its largest
    delay runs, one more is refused by the option with the library's bound in the line."""
    from twr.cli import main
    from twr.hardware.sensing import MAX_DELAY_PERIODS

    base = ["simulate", "--controller", "lfb", "--pitch0", "5", "--t-final", "0.01"]
    base += ["--control-period", "0.001"]
    base += ["--dt", "0.001", "--json"]
    assert main([*base, "--delay", str(MAX_DELAY_PERIODS)]) == 0
    capsys.readouterr()
    with pytest.raises(SystemExit) as refused:
        main([*base, "--delay", str(MAX_DELAY_PERIODS + 1)])
    assert refused.value.code == 2
    err = capsys.readouterr().err
    assert "--delay" in err and f"{MAX_DELAY_PERIODS}" in err and len(err.splitlines()) == 1


def test_an_experiment_refuses_a_robot_file_that_names_another_plant(capsys, tmp_path):
    """`twr experiment --robot` takes the file's parameters and runs the scenario's plant; a
    file that names another plant was silently run on the scenario's: now one line, exit 2."""
    from twr.cli import main

    robot = tmp_path / "robot.toml"
    robot.write_text('[robot]\nbase = "paper"\nplant = "reaction"\nM = 70.0\n')
    assert main(["experiment", "E1", "--quick", "--robot", str(robot), "--show-scenario"]) == 2
    err = capsys.readouterr().err
    assert "names plant = 'reaction'" in err and "'paper' plant" in err
    assert len(err.splitlines()) == 1
    robot.write_text(robot.read_text().replace('plant = "reaction"', 'plant = "paper"'))
    assert main(["experiment", "E1", "--quick", "--robot", str(robot), "--show-scenario"]) == 0
    assert json.loads(capsys.readouterr().out)["robot"]["M"] == 70.0
