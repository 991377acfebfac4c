"""``twr simulate --model 3d`` and ``twr drive``: their JSON is the library's run, their files
are written whole, and a path driven end to end reports the keys the README lists."""

import json
import math

import numpy as np
import pytest

from twr import preset
from twr.cli import main
from twr.design import lfb_turning
from twr.plants.turning import THETA
from twr.sim.references import ConstantReference
from twr.sim.turning import simulate_turning
from twr.sim.turning_loop import TurningLoop

SIM3D = ["simulate", "--model", "3d", "--t-final", "0.1", "--pitch0", "5"]
DRIVE_KEYS = {
    "completed",
    "cross_track_rms_m",
    "max_cross_track_m",
    "max_pitch_deg",
    "peak_torque_Nm",
    "peak_friction_demand",
    "min_normal_force_N",
    "time_s",
}


def _json(capsys, *argv):
    assert main(list(argv)) == 0
    return json.loads(capsys.readouterr().out)


@pytest.mark.parametrize("controller", ["lfb", "lqr"])
def test_simulate_3d_json_is_the_library_run(capsys, controller):
    out = _json(
        capsys,
        *SIM3D,
        "--speed-ref",
        "0.3",
        "--yaw-rate-ref",
        "0.5",
        "--controller",
        controller,
        "--json",
    )
    assert out["model"] == "3d" and out["status"] == "completed" and out["time_s"] == 0.1
    assert out["start_certified"] is (True if controller == "lfb" else None)
    params = preset("paper")
    law = lfb_turning(params) if controller == "lfb" else None
    if law is not None:  # the same run through the API
        spec = TurningLoop(
            params=params,
            controller=law,
            t_final=0.1,
            dt=1e-3,
            reference=ConstantReference(0.3, 0.5),
        )
        x0 = np.zeros(8)
        x0[THETA] = math.radians(5)
        run = simulate_turning(spec, x0)
        assert out["peak_torque_Nm"]["left"] == pytest.approx(
            run.metrics["peak_torque_left_Nm"], rel=1e-14
        )
        assert out["min_normal_force_N"] == pytest.approx(
            run.metrics["min_normal_force_N"], rel=1e-14
        )


def test_simulate_3d_follows_a_profile_file_and_writes_its_files(capsys, tmp_path):
    profile = tmp_path / "profile.csv"
    profile.write_text("t_s,speed_m_s,yaw_rate_rad_s\n0,0,0\n0.05,0.2,0.4\n")
    folder = tmp_path / "run"
    out = _json(
        capsys,
        *SIM3D,
        "--ref-file",
        str(profile),
        "--record-every",
        "10",
        "--json",
        "--out",
        str(folder),
    )
    assert out["inputs"]["run"]["reference"]["kind"] == "profile"
    assert {p.name for p in folder.iterdir()} >= {
        "trajectory.csv",
        "trajectory.npz",
        "metrics.json",
        "figure.png",
    }
    rows = (folder / "trajectory.csv").read_text().splitlines()
    assert rows[0].startswith("t_s,s_m,v_m_s") and len(rows) == 12  # header, 0 to 0.1 s every 10 ms
    last = [float(v) for v in rows[-1].split(",")]
    assert last[-2:] == [0.2, 0.4]  # the profile held after its last row
    assert json.loads((folder / "metrics.json").read_text())["status"] == "completed"


def test_drive_a_short_path_end_to_end(capsys, tmp_path):
    path = tmp_path / "path.toml"
    path.write_text("[path]\nx_m = [0.0, 0.3, 0.5]\ny_m = [0.0, 0.0, 0.05]\n")
    folder = tmp_path / "drive"
    out = _json(
        capsys,
        "drive",
        str(path),
        "--preset",
        "hobby",
        "--speed",
        "0.3",
        "--dt",
        "0.005",
        "--json",
        "--out",
        str(folder),
        "--max-frames",
        "3",
    )
    assert DRIVE_KEYS <= set(out) and set(out["peak_torque_Nm"]) == {"left", "right"}
    assert out["completed"] is True and out["status"] == "arrived"
    # the robot stays within a few centimetres of the polyline and stops near its end
    assert 0.0 < out["cross_track_rms_m"] <= out["max_cross_track_m"] < 0.05
    assert out["min_normal_force_N"] > 0.0 and out["peak_friction_demand"] < 0.2
    assert {p.name for p in folder.iterdir()} >= {
        "path.png",
        "drive.gif",
        "trajectory.csv",
        "trajectory.npz",
        "metrics.json",
    }
    end = [
        float(v or "nan")
        for v in (folder / "trajectory.csv").read_text().splitlines()[-1].split(",")
    ]
    assert math.hypot(end[7] - 0.5, end[8] - 0.05) < 0.05  # X, Y within the arrival radius
