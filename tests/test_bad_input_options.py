"""The bad-input corpus generated over the command line's option table: every option that
takes a number (or a list of numbers) of every command is given NaN, +-inf, 0, a negative
number, 1e308, 1e-320, an empty string and a word. A value the option's type refuses must be
one line naming the option (exit code 2); a value it accepts must run to exit code 0, or 2
with one line, and never to a traceback. The table is read from the parser itself, so an
option added tomorrow is probed the day it is added.

The commands run in-process on short runs; those that compile, start servers or clusters or
run many experiments (sil, web, sweep, reproduce, experiment, bench, arena) are probed at the parser
only: their accepted values are checked by their own tests."""

from __future__ import annotations

import argparse
import re

import pytest

from twr.cli import build_parser, main

#: Values for an option of one number, and for one of a list of numbers.
NUMBER_PROBES = ("nan", "inf", "-inf", "0", "-1", "1e308", "1e-320", "", "abc")
LIST_PROBES = ("nan,1,1", "inf,1,1", "1,1", "-1,1,1", "1e308,1,1", "1e-320,1,1", "", "a,b,c")
#: What is never a value: refused by the option's type itself.
NEVER = ("nan", "inf", "-inf", "", "abc", "nan,1,1", "inf,1,1", "a,b,c")

#: Commands run in-process, each with a short valid command line the probe is added to
#: ({tmp} is a fresh folder of the test, {run} a folder with a short trajectory).
RUNS = {
    "params": [],
    "simulate": ["--controller", "lfb", "--pitch0", "5", "--t-final", "0.1"],
    "compare": ["--pitch0", "5", "--t-final", "0.1"],
    "region": [],
    "contact": ["--pitch0", "5"],
    "export-c": ["--controller", "lfb", "--out", "{tmp}/fw"],
    "mujoco": ["--mu", "1", "--pitch0", "5", "--t-final", "0.05"],
    "animate": ["{run}", "--out", "{tmp}/a.gif", "--max-frames", "2"],
    "drive": ["lane-change", "--t-final", "0.02"],
}
#: Commands probed at the parser only, with their required arguments.
PARSE_ONLY = {
    "sil": ["folder", "--pitch0", "5"],
    "web": [],
    "sweep": ["spec.toml", "--out", "o"],
    "reproduce": [],
    "experiment": ["T"],
    "bench": ["roa"],
    "arena": ["--quick"],
}


def _subparsers() -> dict[str, argparse.ArgumentParser]:
    parser = build_parser()
    (sub,) = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    return dict(sub.choices)


def _numeric_options(parser: argparse.ArgumentParser):
    """(option, is a list) of every option whose value is typed (not a choice or a path)."""
    for action in parser._actions:
        for child in getattr(action, "choices", None) or {}:  # bench's own subcommands
            if isinstance(action.choices, dict):
                yield from _numeric_options(action.choices[child])
        if not action.option_strings or action.type is None or action.choices:
            continue
        name = getattr(action.type, "__qualname__", "")
        listed = not name.startswith("number.")
        yield action.option_strings[-1], listed


def _cases():
    cases = []
    commands = _subparsers()
    assert set(commands) == set(RUNS) | set(PARSE_ONLY), "a new command: add it to RUNS"
    for command, parser in commands.items():
        for option, listed in dict(_numeric_options(parser)).items():
            for value in LIST_PROBES if listed else NUMBER_PROBES:
                cases.append((command, option, value))
    return cases


CASES = _cases()


def test_the_table_covers_every_typed_option():
    """The probes reach each command's options (a parser change cannot empty the corpus)."""
    probed = {(c, o) for c, o, _ in CASES}
    assert ("simulate", "--dt") in probed and ("animate", "--fps") in probed
    assert ("sil", "--step-limit") in probed and ("export-c", "--K") in probed
    assert len(probed) >= 80


@pytest.fixture(scope="module")
def short_run(tmp_path_factory):
    """A folder with the files of a 0.2 s simulate run (for animate)."""
    folder = tmp_path_factory.mktemp("run") / "run"
    argv = ["simulate", "--controller", "lfb", "--pitch0", "5", "--t-final", "0.2"]
    assert main([*argv, "--out", str(folder)]) == 0
    return folder


def _run(argv, capsys) -> tuple[int, str, str]:
    try:
        code = main(argv)
    except SystemExit as exc:  # argparse's own errors
        code = exc.code
    except Exception as exc:  # noqa: BLE001 (a traceback is the failure this test looks for)
        pytest.fail(f"twr {' '.join(argv)} raised {type(exc).__name__}: {exc}")
    out = capsys.readouterr()
    return code, out.out, out.err


@pytest.mark.parametrize(("command", "option", "value"), CASES,
                         ids=[f"{c} {o} {v!r}" for c, o, v in CASES])  # fmt: skip
def test_every_option_takes_a_bad_value_in_one_line(
    capsys, tmp_path, monkeypatch, short_run, command, option, value
):
    monkeypatch.chdir(tmp_path)
    base = RUNS.get(command, PARSE_ONLY.get(command))
    base = [a.format(tmp=tmp_path, run=short_run) for a in base]
    argv = [command, *base, f"{option}={value}"]
    if command in PARSE_ONLY:
        parser = _subparsers()[command]
        try:
            parser.parse_args(argv[1:])
        except SystemExit as exc:
            err = capsys.readouterr().err
            assert exc.code == 2 and option in err and len(err.strip().splitlines()) == 1
        else:
            assert value not in NEVER, f"{option} took {value!r}"
        return
    code, out, err = _run(argv, capsys)
    if value in NEVER:
        assert code == 2, f"{option} took {value!r}"
    assert code in (0, 2), (code, err)
    if code == 2:
        lines = err.strip().splitlines()
        assert len(lines) == 1 and "Traceback" not in err, err
        assert lines[0].startswith(f"twr {command}: error:") or "usage" not in err, err
        if "nan" not in value and "nan" not in " ".join(base):
            assert not re.search(r"\bnan\b", lines[0], re.IGNORECASE), lines[0]
