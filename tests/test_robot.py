"""A robot is read once: :func:`twr.robot.load_robot` gives what the four readers of a robot
file give (parameters, plant, motors, instruments), and ``twr simulate`` with every hardware
option reads the file once."""

from __future__ import annotations

import json

import pytest

from test_cli import run_cli
from twr import params, plants, robot
from twr.hardware import instruments, motor
from twr.hardware.instruments import load_instruments
from twr.hardware.motor import PRESET_MOTORS, load_motor
from twr.params import load_params, preset
from twr.plants import robot_file_plant

FILE = (
    'base = "hobby"\nplant = "paper"\nM = 1.4\n[motor]\nbase = "pololu_37d_30"\n'
    'supply_voltage = 7.4\n[sensors]\nbase = "mpu6050"\n[sensors.accelerometer]\nheight = 0.05\n'
)


def test_load_robot_equals_the_four_readers(tmp_path):
    path = tmp_path / "robot.toml"
    path.write_text(FILE)
    got = robot.load_robot(path)
    assert got.params == load_params(path) and got.params.M == 1.4
    assert got.plant is plants.get_plant(robot_file_plant(path)) is plants.PAPER
    assert got.motor == load_motor(path) and got.motor.supply_voltage == 7.4
    assert got.instruments == load_instruments(path)
    assert got.instruments.accelerometer.height == 0.05
    bare = tmp_path / "bare.toml"
    bare.write_text('base = "paper"\n')
    plain = robot.load_robot(bare)
    assert plain.plant.name == plants.ROBOT_FILE_PLANT and plain.motor is plain.instruments is None


def test_presets_and_another_plant():
    hobby = robot.robot_preset("hobby")
    assert hobby.params == preset("hobby") and hobby.motor == PRESET_MOTORS["hobby"]
    assert hobby.plant is plants.PAPER and hobby.instruments is None
    moved = hobby.on("reaction")
    assert moved.plant is plants.REACTION and moved.params is hobby.params
    with pytest.raises(ValueError, match="plant must be one of"):
        hobby.on("cart")


def test_a_bad_hardware_table_is_an_error_naming_the_file(tmp_path):
    path = tmp_path / "robot.toml"
    path.write_text('base = "hobby"\n[motor]\nbase = "pololu_37d_30"\nresistance = -1\n')
    with pytest.raises(ValueError, match=r"robot file .*robot.toml"):
        robot.load_robot(path)


def test_simulate_reads_the_robot_file_once(capsys, tmp_path, monkeypatch):
    path = tmp_path / "robot.toml"
    path.write_text(FILE)
    reads = []
    original = params.read_toml

    def counted(p, what):
        reads.append(str(p))
        return original(p, what)

    for module in (params, robot, plants, motor, instruments):
        monkeypatch.setattr(module, "read_toml", counted)
    code, out, err = run_cli(
        capsys, "simulate", "--controller", "lfb", "--file", str(path), "--theta-tilde", "60",
        "--pitch0", "5", "--t-final", "0.5", "--control-period", "0.005", "--motor",
        "--sensors", "robot", "--estimator", "kalman", "--json",
    )  # fmt: skip
    assert code == 0, err
    assert json.loads(out)["inputs"]["hardware"]["motor_parameters"]["supply_voltage"] == 7.4
    assert reads == [str(path)]
