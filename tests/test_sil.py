"""Firmware in the loop: the folder of ``twr export-c``, built in float for the host and called
as example.c calls it on the board, follows the Python sampled loop of the same design."""

from __future__ import annotations

import json
import math
from dataclasses import replace

import numpy as np
import pytest

from tolerances import SIL_ENCODER_COUNT, SIL_FLOAT
from tools import require_tool, run_cli
from twr.firmware.sil import Firmware, read_config, sil_simulate
from twr.hardware.estimators import ComplementaryFilter, KalmanFilter
from twr.hardware.instruments import INSTRUMENT_PRESETS, Encoder
from twr.hardware.motor import PRESET_MOTORS
from twr.hardware.sensing import SensorModel

TILT = [0.0, 0.0, math.radians(10.0), 0.0]
LAWS = {
    "lfb": ["--controller", "lfb"],
    "lqr": ["--controller", "lqr"],
}
#: The plants of the test; each law is exported as designed for each (on the reaction plant
#: the LFB is the re-derived law, with a k1 of its valid range for the hobby robot).
PLANTS = {"paper": [], "reaction": ["--plant", "reaction"]}
PLANT_LAW_OPTIONS = {("reaction", "lfb"): ["--k1", "3"]}


@pytest.fixture(scope="module")
def exports(tmp_path_factory):
    """(plant, law) -> an export folder of that law designed for that plant."""
    require_tool("cc", "apt-get install gcc")
    from twr.cli import main

    out = {}
    for plant, plant_options in PLANTS.items():
        for law, options in LAWS.items():
            folder = tmp_path_factory.mktemp(f"{plant}-{law}") / "export"
            argv = ["export-c", *options, *plant_options, "--preset", "hobby"]
            argv += PLANT_LAW_OPTIONS.get((plant, law), [])
            argv += ["--control-period", "0.005", "--torque-limit", "2", "--out", str(folder)]
            assert main(argv) == 0
            out[plant, law] = folder
    return out


@pytest.fixture(scope="module")
def folders(exports):
    """law -> its export for the paper's plant."""
    return {law: exports["paper", law] for law in LAWS}


def test_the_header_records_the_loop_and_reads_back_as_the_design(folders):
    config = read_config(folders["lfb"])
    assert config.control_period == 0.005
    assert config.torque_limit == 2.0
    assert config.motor is None
    firmware = Firmware(folders["lfb"])
    assert firmware.real_size == 4  # built in float
    state = np.array(TILT)
    torque, fault = firmware.step(state)
    expected = float(config.controller(state).torque)
    assert fault == 0
    assert torque == pytest.approx(max(-2.0, min(2.0, expected)), rel=1e-5)


@pytest.mark.parametrize("plant", PLANTS)
@pytest.mark.parametrize("law", sorted(LAWS))
@pytest.mark.parametrize("feedback", ["exact", "noise+delay", "complementary", "kalman"])
def test_firmware_in_the_loop_follows_the_python_sampled_loop(exports, law, plant, feedback):
    ideal = replace(INSTRUMENT_PRESETS["mpu6050"], encoder=Encoder(counts_per_rev=0), seed=4)
    kwargs = {
        "exact": {},
        "noise+delay": {
            "sensor": SensorModel(noise_std=(0, 0.01, 0.01, 0.05), delay_periods=1, seed=3)
        },
        "complementary": {"instruments": ideal, "estimator": ComplementaryFilter()},
        "kalman": {"instruments": ideal, "estimator": KalmanFilter()},
    }[feedback]
    folder = exports[plant, law]
    assert read_config(folder).plant == plant
    result = sil_simulate(folder, initial_state=TILT, t_final=3.0, **kwargs)
    assert result.python.meta["plant"] == plant  # the plant the folder records
    if plant == "reaction" and law == "lfb":
        assert type(result.python.meta["controller"]) is str
        assert "reaction" in result.python.meta["controller"]
    assert result.firmware.status == result.python.status == 0
    assert result.max_pitch_difference < SIL_FLOAT
    # the two differ at all: the firmware is float, not the Python law again
    assert result.max_pitch_difference > 0


@pytest.mark.parametrize("law", sorted(LAWS))
def test_with_counting_encoders_and_motors_the_loops_stay_one_count_apart(folders, law):
    result = sil_simulate(
        folders[law],
        initial_state=[0.0, 0.0, math.radians(5.0), 0.0],
        t_final=3.0,
        instruments=INSTRUMENT_PRESETS["mpu6050"],
        estimator=KalmanFilter(),
        motor=PRESET_MOTORS["hobby"],
    )
    assert result.firmware.status == result.python.status == 0
    assert result.max_pitch_difference < SIL_ENCODER_COUNT


def test_the_command_reports_status_and_difference(folders, capsys):
    code, out, err = run_cli(
        capsys, "sil", str(folders["lfb"]), "--pitch0", "8", "--t-final", "1", "--json"
    )
    assert code == 0, err
    report = json.loads(out)
    assert report["status"] == report["python_status"] == "completed"
    assert 0 < report["max_pitch_difference_deg"] < math.degrees(SIL_FLOAT)


def test_the_command_refuses_bad_input_in_one_line(folders, tmp_path, capsys):
    code, _, err = run_cli(capsys, "sil", str(tmp_path), "--pitch0", "5")
    assert code == 2 and "twr_config.h" in err and len(err.strip().splitlines()) == 1
    code, _, err = run_cli(
        capsys, "sil", str(folders["lqr"]), "--pitch0", "5", "--sensors", "mpu6050"
    )
    assert code == 2 and "--estimator" in err
    code, _, err = run_cli(
        capsys, "sil", str(folders["lqr"]), "--pitch0", "5", "--control-period", "0.0015"
    )
    assert code == 2 and "control_period" in err.replace("--control-period", "control_period")


def test_the_motor_of_the_export_is_recorded_and_drives_the_loop(tmp_path):
    from twr.cli import main

    folder = tmp_path / "export"
    argv = ["export-c", "--controller", "lqr", "--preset", "hobby", "--motor"]
    assert main([*argv, "--control-period", "0.005", "--out", str(folder)]) == 0
    assert read_config(folder).motor == PRESET_MOTORS["hobby"]
    assert "--motor robot" in (folder / "twr_config.h").read_text()
    result = sil_simulate(folder, initial_state=TILT, t_final=1.0)
    assert result.firmware.meta["motor"] == PRESET_MOTORS["hobby"].to_dict()
    assert result.max_pitch_difference < SIL_FLOAT


@pytest.mark.parametrize("law", sorted(LAWS))
def test_the_firmware_filter_in_the_loop_follows_the_python_filter(tmp_path, law, capsys):
    require_tool("cc", "apt-get install gcc")
    from twr.cli import main

    folder = tmp_path / "export"
    argv = ["export-c", *LAWS[law], "--preset", "hobby", "--control-period", "0.005"]
    argv += ["--estimator", "complementary", "--accel-height", "0.1", "--out", str(folder)]
    assert main(argv) == 0
    capsys.readouterr()
    ideal = replace(INSTRUMENT_PRESETS["mpu6050"], encoder=Encoder(counts_per_rev=0), seed=5)
    assert ideal.accelerometer.height == 0.1
    result = sil_simulate(
        folder,
        initial_state=[0.0, 0.0, math.radians(3.0), 0.0],
        t_final=3.0,
        instruments=ideal,
        firmware_estimator=True,
    )
    assert result.firmware.status == result.python.status == 0
    assert 0 < result.max_pitch_difference < SIL_FLOAT
    code, out, err = run_cli(
        capsys,
        "sil",
        str(folder),
        "--pitch0",
        "3",
        "--t-final",
        "1",
        "--sensors",
        "mpu6050",
        "--estimator",
        "firmware",
        "--json",
    )
    assert code == 0, err
    assert json.loads(out)["status"] == "completed"
    # a filter exported for another accelerometer is refused, in one line
    lower = replace(ideal, accelerometer=replace(ideal.accelerometer, height=0.05))
    with pytest.raises(ValueError, match="export it again"):
        sil_simulate(
            folder, initial_state=TILT, t_final=1.0, instruments=lower, firmware_estimator=True
        )


@pytest.mark.parametrize("plant", sorted(PLANTS))
def test_the_firmware_kalman_filter_in_the_loop_follows_the_python_filter(tmp_path, plant):
    """The folder's own Kalman filter (export-c --estimator kalman, float) reads the simulated
    instruments in the loop, against the Python filter of the same design; a loop with other
    instruments than the export's is refused."""
    require_tool("cc", "apt-get install gcc")
    from twr.cli import main

    folder = tmp_path / "export"
    argv = ["export-c", "--controller", "lfb", *PLANTS[plant], "--preset", "hobby"]
    argv += ["--control-period", "0.005", "--estimator", "kalman", "--sensors", "mpu6050"]
    assert main([*argv, "--out", str(folder)]) == 0
    sensors = INSTRUMENT_PRESETS["mpu6050"]
    result = sil_simulate(
        folder,
        initial_state=[0.0, 0.0, math.radians(5.0), 0.0],
        t_final=3.0,
        instruments=sensors,
        firmware_estimator=True,
    )
    assert result.python.meta["plant"] == plant
    assert result.firmware.status == result.python.status == 0
    assert 0 < result.max_pitch_difference < SIL_ENCODER_COUNT
    noisier = replace(sensors, gyro=replace(sensors.gyro, noise_std=2 * sensors.gyro.noise_std))
    with pytest.raises(ValueError, match="export it again"):
        sil_simulate(folder, initial_state=TILT, t_final=0.5, instruments=noisier,
                     firmware_estimator=True)  # fmt: skip
