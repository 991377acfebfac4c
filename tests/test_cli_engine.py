"""twr simulate --engine numpy|c|auto: the two engines give the same noisy, delayed (and
estimated) trajectory for the same seed, and metrics.json records the engine used."""

import json

import numpy as np
import pytest

from tolerances import C_VS_PYTHON, ESTIMATED_C_VS_PYTHON
from tools import run_cli
from twr.sim.c import binding as cengine
from twr.sim.trajectory import load_npz

pytestmark = pytest.mark.skipif(not cengine.available(), reason="the C engine is not built")

BASE = ("simulate", "--controller", "lfb", "--pitch0", "10", "--t-final", "2")
NOISY = ("--control-period", "0.01", "--noise", "0.05,0.5,5", "--delay", "2", "--seed", "7")
HOBBY = ("simulate", "--controller", "lfb", "--preset", "hobby", "--theta-tilde", "60")
ESTIMATED = ("--pitch0", "5", "--t-final", "2", "--control-period", "0.005", "--motor")
SENSORS = ("--sensors", "mpu6050", "--estimator", "kalman", "--seed", "4")


def _run(capsys, tmp_path, args, engine):
    out = tmp_path / engine
    code, _, err = run_cli(capsys, *args, "--engine", engine, "--out", str(out), "--json")
    assert code == 0, err
    metrics = json.loads((out / "metrics.json").read_text())
    return metrics, load_npz(out / "trajectory.npz")


@pytest.mark.parametrize(
    "args, tol",
    [((*BASE, *NOISY), C_VS_PYTHON), ((*HOBBY, *ESTIMATED, *SENSORS), ESTIMATED_C_VS_PYTHON)],
    ids=["noisy-delayed", "kalman-motors"],
)
def test_both_engines_give_the_same_trajectory_from_the_command_line(capsys, tmp_path, args, tol):
    runs = {engine: _run(capsys, tmp_path, args, engine) for engine in ("numpy", "c", "auto")}
    for engine, (metrics, _) in runs.items():
        assert metrics["inputs"]["run"]["engine"] == engine
    assert runs["numpy"][0]["engine"] == "numpy"
    assert runs["c"][0]["engine"] == runs["auto"][0]["engine"] == "c"
    a, b = runs["numpy"][1], runs["c"][1]
    np.testing.assert_array_equal(a.status, b.status)
    gap = np.abs(a.state - b.state) / np.maximum(1.0, np.abs(a.state))
    assert np.nanmax(gap) <= tol
    # the noise is there: another seed gives another run
    other = _run(capsys, tmp_path / "other", (*args, "--seed", "8"), "c")[1]
    assert np.nanmax(np.abs(other.state - b.state)) > 1e-6


def test_a_bad_engine_exits_2_in_one_line(capsys):
    code, _, err = run_cli(capsys, *BASE, "--engine", "gpu")
    assert code == 2 and "--engine" in err and len(err.strip().splitlines()) == 1
