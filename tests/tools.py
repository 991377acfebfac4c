"""Helpers of the tests: the command line run in-process, and system tools (a missing tool
skips with the reason and the install command, but fails under CI (CI=true), where every
tool must be present)."""

from __future__ import annotations

import os
import shutil

import pytest

__all__ = ["require_tool", "in_ci", "run_cli", "dop853_samples"]


def run_cli(capsys, *args):
    """Run ``twr ARGS`` in-process: (exit code, stdout, stderr); argparse's exits included."""
    from twr.cli import main

    try:
        code = main(list(args))
    except SystemExit as exc:
        code = exc.code
    out = capsys.readouterr()
    return code, out.out, out.err


def dop853_samples(rhs, state0, t_eval):
    """``rhs(t, x)`` integrated by DOP853 at rtol 1e-10, atol 1e-12 from ``state0``, the states
    at the times ``t_eval`` (rows): the tight-tolerance reference of the agreement tests."""
    from scipy.integrate import solve_ivp

    sol = solve_ivp(
        rhs, (0.0, t_eval[-1]), state0, method="DOP853", rtol=1e-10, atol=1e-12, t_eval=t_eval
    )
    assert sol.status == 0, sol.message
    return sol.y.T


def in_ci() -> bool:
    """Whether the tests run under CI (the environment variable CI is "true")."""
    return os.environ.get("CI", "").lower() == "true"


def require_tool(name: str, install: str) -> str:
    """The path of the executable ``name``; skips the test (one line: what is missing and
    the command that installs it) when it is absent, and fails instead under CI."""
    path = shutil.which(name)
    if path:
        return path
    message = f"{name} not found (install: {install})"
    if in_ci():
        pytest.fail(f"{message}; CI=true requires it")
    pytest.skip(message)
