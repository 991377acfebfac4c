"""The twr command line: JSON outputs, files written, and one-line errors with exit code 2."""

import json
import math
import subprocess
import sys

import pytest

from tolerances import JSON_DIGITS
from tools import run_cli
from twr.design import DEFAULT_THETA_TILDE_DEG


def run_process(*args):
    """Run ``python -m twr.cli ARGS`` in a new process (for what only a process shows: the
    exit status of the interpreter and the absence of a traceback)."""
    return subprocess.run([sys.executable, "-m", "twr.cli", *args], capture_output=True, text=True)


def test_params_json_has_the_derived_groups(capsys):
    code, out, _ = run_cli(capsys, "params", "--json")
    data = json.loads(out)
    assert code == 0
    assert {"a", "delta", "b", "time_scale_s", "speed_scale_m_s", "torque_scale_Nm"} <= set(data)
    assert data["params"]["M"] == 43.0
    assert data["a"] == pytest.approx(1.30 / (43.0 * 0.19**2))


def test_params_from_a_file(capsys, tmp_path):
    path = tmp_path / "robot.toml"
    path.write_text('[robot]\nbase = "paper"\nM = 80.0\nl = 0.5\n')
    code, out, _ = run_cli(capsys, "params", "--file", str(path), "--json")
    assert code == 0 and json.loads(out)["params"]["M"] == 80.0


def test_simulate_writes_trajectory_figure_and_metrics(capsys, tmp_path):
    code, out, _ = run_cli(
        capsys,
        "simulate",
        "--controller",
        "lqr",
        "--pitch0",
        "10",
        "--speed-ref",
        "0.2",
        "--t-final",
        "3",
        "--out",
        str(tmp_path),
        "--json",
    )
    data = json.loads(out)
    assert code == 0
    keys = {
        "status",
        "settling_time_pitch_s",
        "settling_time_speed_s",
        "overshoot_pitch_pct",
        "ise_pitch_rad2s",
        "peak_torque_Nm",
        "initial_torque_Nm",
        "torque_energy_N2m2s",
    }
    assert keys <= set(data)
    assert data["status"] == "completed"
    for name in ("trajectory.csv", "trajectory.npz", "figure.png", "metrics.json"):
        assert (tmp_path / name).stat().st_size > 0
    assert json.loads((tmp_path / "metrics.json").read_text())["status"] == "completed"


def test_simulate_with_noise_and_delay(capsys):
    args = [
        "simulate",
        "--controller",
        "lqr",
        "--q",
        "1,10000,1",
        "--pitch0",
        "10",
        "--control-period",
        "0.01",
        "--t-final",
        "3",
        "--json",
    ]
    code, out, _ = run_cli(capsys, *args, "--delay", "6")
    assert code == 0 and json.loads(out)["status"] == "fell"
    code, out, _ = run_cli(capsys, *args, "--noise", "0.05,0.5,5", "--seed", "3")
    assert code == 0 and json.loads(out)["status"] == "completed"


def test_simulate_lfb_table(capsys):
    code, out, _ = run_cli(
        capsys,
        "simulate",
        "--controller",
        "lfb",
        "--gains",
        "designed",
        "--theta-tilde",
        "60",
        "--pitch0",
        "20",
        "--t-final",
        "2",
    )
    assert code == 0
    assert "LFB: completed" in out and "initial torque (N m)" in out


def test_region_json_certifies_85_degrees_with_the_gains_for_86(capsys):
    code, out, _ = run_cli(capsys, "region", "--pitch0", "85", "--json")
    data = json.loads(out)
    assert code == 0
    assert data["theta_tilde_deg"] == pytest.approx(DEFAULT_THETA_TILDE_DEG)
    assert data["certified"] is False
    code, out, _ = run_cli(capsys, "region", "--pitch0", "85", "--theta-tilde", "86", "--json")
    data = json.loads(out)
    assert data["theta_tilde_deg"] == pytest.approx(86.0)
    assert data["certified"] is True
    assert data["omega1_level"] == pytest.approx(data["kd"] * data["omega0_level"])
    code, out, _ = run_cli(capsys, "region", "--k1", "4", "--pitch0", "61", "--json")
    assert json.loads(out)["certified"] is False
    assert json.loads(out)["theta_tilde_deg"] == pytest.approx(60.0)


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (
            ["simulate", "--controller", "lfb", "--pitch0", "95"],
            "--pitch0: must be in (-90, 90) deg",
        ),
        (["simulate", "--controller", "lfb", "--pitch0", "abc"], "--pitch0: must be a number"),
        (["simulate", "--controller", "pid", "--pitch0", "5"], "--controller: invalid choice"),
        (
            ["simulate", "--controller", "lfb", "--pitch0", "5", "--k1", "0.5"],
            "--k1 must be greater than 1.001",
        ),
        (
            ["simulate", "--controller", "lqr", "--pitch0", "5", "--q", "1,2"],
            "--q: must be three numbers",
        ),
        (
            ["simulate", "--controller", "lqr", "--pitch0", "5", "--dt", "0"],
            "--dt: must be in (0, 0.1] s",
        ),
        (
            ["simulate", "--controller", "lqr", "--pitch0", "5", "--torque-limit", "-3"],
            "--torque-limit: must be in (0, inf) N m",
        ),
        (["region", "--k1", "3", "--theta-tilde", "40"], "give --k1 or --theta-tilde, not both"),
        (["params", "--preset", "segway"], "--preset: invalid choice"),
        (
            ["simulate", "--controller", "lfb", "--pitch0", "5", "--delay", "2"],
            "--noise and --delay need a sampled controller",
        ),
        (
            ["simulate", "--controller", "lfb", "--pitch0", "5", "--noise", "1,2"],
            "--noise: must be three numbers V,P,R >= 0",
        ),
    ],
)
def test_bad_input_is_one_line_with_exit_code_2(capsys, args, needle):
    code, _, err = run_cli(capsys, *args)
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert needle in lines[0]


@pytest.mark.parametrize(
    "args",
    [
        ["simulate", "--controller", "lfb", "--pitch0", "abc"],  # rejected by the parser
        ["region", "--k1", "3", "--theta-tilde", "40"],  # rejected by the command
    ],
)
def test_a_process_exits_2_without_a_traceback(args):
    proc = run_process(*args)
    assert proc.returncode == 2
    assert len(proc.stderr.strip().splitlines()) == 1 and "Traceback" not in proc.stderr


def test_bad_robot_file_is_one_line(tmp_path):
    path = tmp_path / "robot.toml"
    path.write_text('[robot]\nbase = "paper"\nM = -1\n')
    proc = run_process("params", "--file", str(path))
    assert proc.returncode == 2
    assert proc.stderr.strip() == (
        f"twr params: error: robot file {path}: M (body mass, kg) must be a finite number in "
        "(0.001, 10000] kg; got -1"
    )


ALL_COMMANDS = [
    "params",
    "simulate",
    "region",
    "experiment",
    "reproduce",
    "web",
    "export-c",
    "sil",
    "bench",
    "sweep",
    "arena",
    "animate",
    "compare",
    "contact",
    "mujoco",
    "drive",
]


def test_the_command_list_is_complete():
    from twr.cli import build_parser

    sub = next(a for a in build_parser()._actions if a.dest == "command")
    assert sorted(sub.choices) == sorted(ALL_COMMANDS)


@pytest.mark.parametrize("command", ALL_COMMANDS)
def test_every_command_has_help(capsys, command):
    code, out, _ = run_cli(capsys, command, "--help")
    assert code == 0 and "usage: twr" in out


def test_defaults_are_the_designed_gains_and_the_robots_lqr_weights(capsys):
    from twr import LQRController, preset
    from twr.design import lfb_gains, lqr_default_weights

    params = preset("paper")
    code, out, _ = run_cli(capsys, "region", "--json")
    designed = lfb_gains(params, "designed")
    assert (
        code == 0
        and json.loads(out)["kd"] == pytest.approx(designed.kd, rel=JSON_DIGITS)
        and designed.kd != pytest.approx(lfb_gains(params, "paper").kd)
    )
    args = ("simulate", "--controller", "lqr", "--pitch0", "10", "--t-final", "0.1", "--json")
    code, out, _ = run_cli(capsys, *args)
    q, r = lqr_default_weights(params)
    want = list(LQRController.lqr(params, q=q, r=r).K)
    assert json.loads(out)["K"] == pytest.approx(want, rel=JSON_DIGITS)


def test_nan_metrics_become_null_in_json(capsys):
    code, out, _ = run_cli(
        capsys, "simulate", "--controller", "lqr", "--pitch0", "10", "--t-final", "0.5", "--json"
    )
    data = json.loads(out)
    assert data["settling_time_speed_s"] is None or math.isfinite(data["settling_time_speed_s"])
