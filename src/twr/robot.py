"""A robot as one object: its parameters, its plant (the model of its motion), its own motors
and instruments, read and validated once from a preset or a robot file and handed down.

A robot file is a TOML file with the parameters at the top level or under ``[robot]`` (a
``plant`` key beside them), and optionally ``[motor]`` (:mod:`twr.hardware.motor`) and ``[sensors]``
(:mod:`twr.hardware.instruments`) tables.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

from twr.hardware.instruments import Instruments, instruments_from_table
from twr.hardware.motor import PRESET_MOTORS, MotorModel, motor_from_table
from twr.params import RobotParams, params_from_table, preset, read_toml, robot_table
from twr.plants import PAPER, ROBOT_FILE_PLANT, Plant, get_plant, plant_of_table

__all__ = ["Robot", "robot_preset", "load_robot", "robot_from_data"]


@dataclass(frozen=True)
class Robot:
    """A robot: ``params`` (SI), the ``plant`` it moves by, its own ``motor`` (None when it
    has none) and ``instruments`` (None when it has none), and ``source``, where it was read
    (``"preset paper"``, ``"robot file path.toml"``), for messages."""

    params: RobotParams
    plant: Plant = PAPER
    motor: MotorModel | None = None
    instruments: Instruments | None = None
    source: str = "preset paper"

    def __post_init__(self):
        if not isinstance(self.params, RobotParams):
            raise ValueError(f"robot params must be a RobotParams; got {self.params!r}")
        object.__setattr__(self, "plant", get_plant(self.plant))

    def on(self, plant: str | Plant) -> Robot:
        """The same robot on another plant model (``--plant``)."""
        return replace(self, plant=get_plant(plant))


def robot_preset(name: str = "paper") -> Robot:
    """The preset robot ``name`` (:data:`twr.params.PRESETS`) on the paper's plant, with the
    motors of :data:`twr.hardware.motor.PRESET_MOTORS` where it has them."""
    return Robot(preset(name), PAPER, PRESET_MOTORS.get(name), None, f"preset {name}")


def load_robot(path: str | Path) -> Robot:
    """The robot of a robot file, its tables read and validated at once; its plant is the
    file's ``plant`` key (:data:`twr.plants.ROBOT_FILE_PLANT` when it has none). Every
    problem is a ``ValueError`` naming the file and the field."""
    return robot_from_data(read_toml(path, "robot file"), f"robot file {path}")


def robot_from_data(data: dict, where: str) -> Robot:
    """The robot of a parsed robot file (:func:`load_robot`); ``where`` names it in errors."""
    table = robot_table(data, where)
    params = params_from_table(table, where)
    plant = plant_of_table(table, where, ROBOT_FILE_PLANT)
    motor = motor_from_table(data["motor"], where) if "motor" in data else None
    sensors = data.get("sensors")
    instruments = None if sensors is None else instruments_from_table(sensors, where)
    return Robot(params, get_plant(plant), motor, instruments, where)
