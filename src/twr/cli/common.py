"""Shared pieces of the command line: one-line errors, range-checked option types, the robot
options and JSON output."""

from __future__ import annotations

import argparse
import math
import os
import sys
import tempfile
from pathlib import Path

from twr.params import PRESETS
from twr.plants import PLANT_NAMES, ROBOT_FILE_PLANT
from twr.robot import Robot, load_robot, robot_preset
from twr.util.serialise import dumps

__all__ = [
    "CliError",
    "OneLineParser",
    "number",
    "print_json",
    "display",
    "add_robot_options",
    "robot_from_args",
    "output_folder",
    "output_file",
    "add_dask_options",
]


class CliError(Exception):
    """A user error: printed as one line, exit code 2."""


class OneLineParser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are one line on stderr (exit code 2), no usage dump."""

    def error(self, message: str):  # noqa: D102 (argparse API)
        self.exit(2, f"{self.prog}: error: {message}\n")


def number(
    low: float = -math.inf,
    high: float = math.inf,
    *,
    unit: str = "",
    low_open: bool = True,
    high_open: bool = True,
    integer: bool = False,
):
    """An argparse type: a finite number in the given range, with a message naming it."""
    lo_b, hi_b = ("(" if low_open else "["), (")" if high_open else "]")
    allowed = f"{lo_b}{low:g}, {high:g}{hi_b}" + (f" {unit}" if unit else "")

    def parse(text: str):
        try:
            value = int(text) if integer else float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"must be {'an integer' if integer else 'a number'} in {allowed}; got {text!r}"
            ) from None
        ok = (
            math.isfinite(value)
            and (value > low if low_open else value >= low)
            and (value < high if high_open else value <= high)
        )
        if not ok:
            raise argparse.ArgumentTypeError(f"must be in {allowed}; got {text}")
        return value

    return parse


def add_robot_options(parser: argparse.ArgumentParser) -> None:
    """Add --preset / --file (the robot) to ``parser``."""
    group = parser.add_mutually_exclusive_group()
    group.add_argument(
        "--preset",
        choices=sorted(PRESETS),
        default=None,
        help="named parameter set (default: paper, Table I of the paper)",
    )
    group.add_argument(
        "--file",
        metavar="ROBOT.toml",
        default=None,
        help="robot parameters from a TOML file (keys M, m, I, Ip, l, r, g; SI)",
    )


def robot_from_args(args) -> Robot:
    """The robot chosen by --preset / --file (default: the paper's), its file read and
    validated once, on the plant of --plant when the command has it and it is given."""
    if getattr(args, "file", None):
        robot = load_robot(args.file)
    else:
        robot = robot_preset(getattr(args, "preset", None) or "paper")
    plant = getattr(args, "plant", None)
    return robot.on(plant) if plant else robot


def display(value) -> str:
    """A value for a table: floats with 6 significant digits (no 0.08600000000000001),
    NaN as "none", everything else as str."""
    if isinstance(value, float):
        return "none" if math.isnan(value) else f"{value:.6g}"
    return str(value)


#: Where the robot of --preset / --file has its plant: the default of --plant.
ROBOT_PLANT = (
    f"the robot file's plant key ({ROBOT_FILE_PLANT} if it has none), paper for the presets"
)


def add_plant_option(parser: argparse.ArgumentParser, robot_plant: str = ROBOT_PLANT) -> None:
    """Add --plant (the plant model simulated and designed for) to ``parser``; its default
    (None) is always the robot's own plant, which ``robot_plant`` says where to find."""
    parser.add_argument(
        "--plant",
        choices=PLANT_NAMES,
        default=None,
        help="paper: eqs. 1-2 as printed, the wheel torque does not act on the body; "
        "reaction: the motor sits between body and wheels, so the body feels -T (every real "
        f"robot). Default: the robot's own, {robot_plant}",
    )


def print_json(data) -> None:
    """Print ``data`` as JSON (NaN as null) on stdout."""
    sys.stdout.write(dumps(data) + "\n")


def _writable_folder(folder: Path) -> bool:
    """Whether a file can be created in ``folder`` (tried, since permission bits do not tell
    for root, read-only mounts or /proc)."""
    try:
        with tempfile.TemporaryFile(dir=folder):
            return True
    except OSError:
        return False


def _check_path(path, option: str, kind: str) -> Path:
    text = os.fspath(path) if path is not None else ""
    if not text.strip():
        raise CliError(f"{option} must name a {kind}; got an empty path")
    if "\0" in text:
        raise CliError(f"{option} must not contain a NUL character; got {text!r}")
    target = Path(text)
    existing = target
    while not existing.exists() and not existing.is_symlink():
        if existing.parent == existing:
            break
        existing = existing.parent
    if existing != target and not existing.is_dir():
        raise CliError(f"{option} {text} is below {existing}, which is a file, not a folder")
    return target


def output_folder(path, option: str = "--out") -> Path:
    """The folder ``path`` given to ``option``, checked before any computation: refused (one
    line, exit 2) when empty, a file, below a file, or not writable. It is not created."""
    target = _check_path(path, option, "folder")
    if target.exists() and not target.is_dir():
        raise CliError(f"{option} {target} is a file; give a folder")
    probe = target if target.is_dir() else _nearest_existing(target)
    if not _writable_folder(probe):
        raise CliError(f"{option} {target} is not writable (no file can be created in {probe})")
    return target


def output_file(path, option: str = "--out") -> Path:
    """The file ``path`` given to ``option``, checked like :func:`output_folder`: refused when
    empty, a folder, below a file, or in a folder where no file can be created."""
    target = _check_path(path, option, "file")
    if target.is_dir():
        raise CliError(f"{option} {target} is a folder; give a file name")
    folder = target.parent if target.parent.is_dir() else _nearest_existing(target)
    if not _writable_folder(folder):
        raise CliError(f"{option} {target} is not writable (no file can be created in {folder})")
    return target


def _nearest_existing(path: Path) -> Path:
    path = path.absolute()
    while not path.exists():
        path = path.parent
    return path


def add_dask_options(parser: argparse.ArgumentParser, default: str | None, what: str) -> None:
    """Add --scheduler (``default``; the help's first words ``what``) and --workers (of a
    local cluster, default 2) to ``parser``: the Dask options of twr sweep and twr arena."""
    parser.add_argument(
        "--scheduler",
        default=default,
        metavar="threads|processes|ADDRESS",
        help=what,
    )
    parser.add_argument(
        "--workers",
        type=number(1, 256, low_open=False, high_open=False, integer=True),
        default=2,
        help="workers of the local cluster (default 2)",
    )
