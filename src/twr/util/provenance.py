"""What produced a result: the package version, the git commit of the source tree when there is
one, the command line, and the inputs of a run, recorded beside every metrics file so that a
number can be traced back and reproduced."""

from __future__ import annotations

import shlex
import subprocess
import sys
from functools import lru_cache
from importlib import metadata
from pathlib import Path

__all__ = ["package_version", "git_commit", "command_line", "provenance"]


def package_version() -> str:
    """The installed twr version (from the package's metadata)."""
    try:
        return metadata.version("twr")
    except metadata.PackageNotFoundError:  # run from a source tree that is not installed
        return "unknown"


@lru_cache(maxsize=1)
def git_commit() -> str | None:
    """The commit of the source tree this package runs from (with ``+dirty`` when it has
    uncommitted changes), or None outside a git checkout (a wheel install) or without git."""
    root = Path(__file__).resolve().parents[3]
    if not (root / ".git").exists():
        return None
    try:
        commit = subprocess.run(
            ["git", "-C", str(root), "rev-parse", "HEAD"],
            capture_output=True,
            text=True,
            timeout=5,
        )
        if commit.returncode != 0:
            return None
        dirty = subprocess.run(
            ["git", "-C", str(root), "status", "--porcelain", "--untracked-files=no"],
            capture_output=True,
            text=True,
            timeout=5,
        )
    except (OSError, subprocess.SubprocessError):
        return None
    return commit.stdout.strip() + ("+dirty" if dirty.stdout.strip() else "")


def command_line(argv: list[str] | None = None) -> str:
    """The command as typed (``twr`` and its arguments, shell-quoted)."""
    args = sys.argv[1:] if argv is None else argv
    return shlex.join(["twr", *args])


def provenance(argv: list[str] | None = None, **inputs) -> dict:
    """The ``inputs`` of a run (robot, controller and gains, start, step, ...) with the command
    line, the package version and the git commit (None when there is none)."""
    return {
        **inputs,
        "command": command_line(argv),
        "twr_version": package_version(),
        "git_commit": git_commit(),
    }
