"""``twr simulate`` outputs people reuse: start options, recording, trajectories that end at a
fall, the inputs in metrics.json, readable numbers, and refused options of the other law."""

from __future__ import annotations

import csv
import json
import math
import re

import numpy as np
import pytest

from tools import run_cli
from twr.sim.trajectory import load_npz


def rows(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


@pytest.mark.parametrize(
    "args,message",
    [
        (["--controller", "lqr", "--k1", "4"], "--k1 is for --controller lfb"),
        (["--controller", "lqr", "--gains", "paper", "--kd", "2"], "--gains, --kd are for"),
        (["--controller", "lqr", "--variant", "printed"], "--variant is for --controller lfb"),
        (["--controller", "lfb", "--q", "1,2,3"], "--q is for --controller lqr"),
        (["--controller", "lfb", "--r", "2"], "--r is for --controller lqr"),
    ],
)
def test_options_of_the_other_controller_are_an_error(capsys, args, message):
    code, out, err = run_cli(capsys, "simulate", *args, "--pitch0", "5", "--t-final", "0.1")
    assert code == 2 and out == ""
    assert err.startswith("twr simulate: error: ") and message in err
    assert len(err.strip().splitlines()) == 1


def test_a_start_outside_the_certified_tilt_says_so(capsys):
    base = ["simulate", "--controller", "lfb", "--theta-tilde", "60", "--t-final", "0.2"]
    code, out, _ = run_cli(capsys, *base, "--pitch0", "65")
    assert (
        code == 0
        and "outside the certified region (theta_tilde = 60 deg, certified tilt 59.98 deg)" in out
    )
    code, out, _ = run_cli(capsys, *base, "--pitch0", "65", "--json")
    assert json.loads(out)["start_certified"] is False
    code, out, _ = run_cli(capsys, *base, "--pitch0", "10", "--json")
    assert json.loads(out)["start_certified"] is True
    code, out, _ = run_cli(capsys, *base, "--pitch0", "10")
    assert "outside" not in out


def test_start_options_and_recording(capsys, tmp_path):
    code, _, _ = run_cli(
        capsys, "simulate", "--controller", "lqr", "--pitch0", "5", "--speed0", "0.4",
        "--x0", "-1.5", "--t-final", "1", "--dt", "0.002", "--record-every", "10",
        "--out", str(tmp_path), "--json",
    )  # fmt: skip
    assert code == 0
    table = rows(tmp_path / "trajectory.csv")
    assert len(table) == 1 / (0.002 * 10) + 1
    first = table[0]
    assert float(first["x_m"]) == -1.5 and float(first["xdot_m_s"]) == 0.4
    assert float(first["theta_rad"]) == pytest.approx(math.radians(5.0), rel=1e-15)
    assert float(table[1]["t_s"]) == pytest.approx(0.02, rel=1e-12)


def test_a_fall_ends_the_trajectory_without_nan_rows(capsys, tmp_path):
    code, out, _ = run_cli(
        capsys, "simulate", "--controller", "lqr", "--q", "1,10000,1", "--pitch0", "10",
        "--control-period", "0.01", "--delay", "6", "--t-final", "3", "--out", str(tmp_path),
        "--json",
    )  # fmt: skip
    data = json.loads(out)
    assert code == 0 and data["status"] == "fell"
    text = (tmp_path / "trajectory.csv").read_text()
    assert "nan" not in text.lower()
    table = rows(tmp_path / "trajectory.csv")
    last = table[-1]  # the sample where the fall was detected: past 90 degrees, no torque
    assert float(last["t_s"]) < 3.0 and abs(float(last["theta_rad"])) >= math.pi / 2
    assert last["torque_Nm"] == ""
    traj = load_npz(tmp_path / "trajectory.npz")
    assert not np.isnan(traj.state).any() and traj.t[-1] == pytest.approx(traj.end_time)


def test_metrics_json_records_the_inputs(capsys, tmp_path):
    args = [
        "simulate", "--controller", "lfb", "--gains", "paper", "--theta-tilde", "80",
        "--pitch0", "20", "--t-final", "0.5", "--dt", "0.002", "--out", str(tmp_path),
    ]  # fmt: skip
    assert run_cli(capsys, *args)[0] == 0
    inputs = json.loads((tmp_path / "metrics.json").read_text())["inputs"]
    assert inputs["robot"]["M"] == 43.0 and set(inputs["robot"]) == {
        "M", "m", "I", "Ip", "l", "r", "g",
    }  # fmt: skip
    assert inputs["controllers"]["LFB"]["theta_tilde_deg"] == pytest.approx(80.0)
    assert inputs["initial_state"] == {
        "x_m": 0.0, "speed_m_s": 0.0, "pitch_deg": 20.0, "pitch_rate_deg_s": 0.0,
    }  # fmt: skip
    assert inputs["run"]["dt_s"] == 0.002 and inputs["run"]["t_final_s"] == 0.5
    assert inputs["command"].startswith("twr simulate --controller lfb --gains paper")
    assert "twr_version" in inputs and "git_commit" in inputs


def test_numbers_print_at_a_readable_precision(capsys):
    args = ["simulate", "--controller", "lfb", "--pitch0", "10", "--dt", "0.002", "--t-final", "1"]
    code, table, _ = run_cli(capsys, *args)
    code_json, data, _ = run_cli(capsys, *args, "--json")
    assert code == code_json == 0
    noise = re.compile(r"\d\.\d*(?:0{6,}|9{6,})\d")  # 0.08600000000000001, 39.999999999999986
    assert not noise.search(table), table
    assert not noise.search(data), data


def test_library_errors_name_the_options_as_typed(capsys):
    code, out, err = run_cli(
        capsys, "simulate", "--controller", "lqr", "--pitch0", "5", "--t-final", "1",
        "--control-period", "0.0015",
    )  # fmt: skip
    assert code == 2 and out == ""
    assert err.startswith("twr simulate: error: --control-period must be")
    assert "--dt = 0.001 s" in err and "control_period" not in err


@pytest.mark.parametrize("plant", ["paper", "reaction"])
def test_simulate_prints_the_contact_and_lyapunov_metrics_on_both_plants(capsys, plant):
    base = ["simulate", "--controller", "lfb", "--plant", plant, "--pitch0", "30",
            "--t-final", "1"]  # fmt: skip
    code, out, _ = run_cli(capsys, *base, "--json")
    report = json.loads(out)
    assert code == 0
    assert report["peak_friction_demand"] > 0.2 and report["min_normal_force_N"] > 0.0
    assert report["lifted_off"] is False and report["liftoff_time_s"] is None
    # the certified law's V never rises above its start
    assert report["lyapunov_max_ratio"] == pytest.approx(1.0)
    code, out, _ = run_cli(capsys, *base)
    assert "peak friction |F_t|/F_n" in out and "wheels lifted off            no" in out
