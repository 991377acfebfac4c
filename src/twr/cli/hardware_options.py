"""Command-line options of the robot's hardware in a run: --motor, --sensors, --estimator
(docs/hardware.md)."""

from __future__ import annotations

from dataclasses import asdict, replace

from twr.cli.common import CliError, number
from twr.firmware.complementary import estimator_files
from twr.hardware.estimators import ComplementaryFilter, KalmanFilter
from twr.hardware.instruments import INSTRUMENT_PRESETS
from twr.hardware.motor import MOTOR_PRESETS, PRESET_MOTORS

__all__ = [
    "add_hardware_options",
    "hardware_kwargs",
    "hardware_inputs",
    "motor_from_args",
    "add_motor_option",
    "add_sensors_option",
    "add_estimator_option",
    "add_firmware_estimator_options",
    "firmware_estimator_files",
    "ESTIMATORS",
]

#: The estimators of --estimator, with their default settings.
ESTIMATORS = {"kalman": KalmanFilter, "complementary": ComplementaryFilter}

#: --motor without a name: the robot's own motor.
OWN = "robot"


def add_motor_option(p, text: str) -> None:
    """Add --motor [PRESET] (without a name: the robot's own) with the help ``text``."""
    names = [OWN, *sorted(MOTOR_PRESETS)]
    p.add_argument("--motor", nargs="?", const=OWN, default=None, choices=names, help=text)


def add_hardware_options(p) -> None:
    """Add --motor, --sensors and --estimator to the parser ``p``."""
    g = p.add_argument_group("hardware (--sensors and --estimator need --control-period)")
    add_motor_option(
        g,
        "DC motors and driver between the law and the wheels: a motor preset, or without "
        "a name the robot's own (the [motor] table of --file, or the preset's motors)",
    )
    add_sensors_option(
        g,
        "gyro, accelerometer and encoders read at each control instant (seeded by --seed): "
        "a preset, or robot for the [sensors] table of --file",
    )
    add_estimator_option(
        g, "the filter from the --sensors readings to the state the controller sees"
    )


def add_sensors_option(p, text: str, *, own: bool = True) -> None:
    """Add --sensors (an instrument preset, or with ``own`` the robot's own table; default
    none) with the help ``text`` to ``p``."""
    names = [*([OWN] if own else []), *INSTRUMENT_PRESETS]
    p.add_argument("--sensors", choices=sorted(names), default=None, help=text)


def add_estimator_option(p, text: str, extra: tuple[str, ...] = ()) -> None:
    """Add --estimator (one of :data:`ESTIMATORS`, or of ``extra``; default none) with the
    help ``text`` to ``p``."""
    p.add_argument("--estimator", choices=[*sorted(ESTIMATORS), *extra], default=None, help=text)


def _own(args, flag: str, table: str, found):
    """The robot's own hardware table ``table`` for ``flag`` (``found``, None when absent)."""
    if found is None and getattr(args, "file", None):
        raise CliError(f"{flag}: robot file {args.file} has no [{table}] table")
    return found


def _sensors(args, robot):
    if args.sensors != OWN:
        return INSTRUMENT_PRESETS[args.sensors]
    found = _own(args, "--sensors", "sensors", robot.instruments)
    if found is None:
        raise CliError("--sensors robot reads the [sensors] table of --file: give --file")
    return found


def _motor(args, robot):
    if args.motor is None:
        return None
    if args.motor != OWN:
        return MOTOR_PRESETS[args.motor]
    found = _own(args, "--motor", "motor", robot.motor)
    if found is None:
        name = getattr(args, "preset", None) or "paper"
        raise CliError(
            f"--motor: preset {name!r} has no motors; name one of {sorted(MOTOR_PRESETS)} or "
            f"use a preset with motors {sorted(PRESET_MOTORS)}"
        )
    return found


def motor_from_args(args, robot):
    """The MotorModel of --motor (a preset, or the robot's own), or None without --motor."""
    return _motor(args, robot)


def add_firmware_estimator_options(p) -> None:
    """Add --estimator complementary|kalman, --accel-height and --sensors to export-c."""
    add_estimator_option(
        p,
        "also write the filter in C: twr_complementary.h (default settings) or "
        "twr_kalman.h (designed for --sensors and --motor); needs --control-period",
    )
    text = "the accelerometer's height above the axle, m, for --estimator complementary"
    height = number(-100, 100, unit="m")
    p.add_argument("--accel-height", type=height, default=0.0, metavar="M", help=text)
    add_sensors_option(
        p, "the instruments --estimator kalman is designed for (their noise, the height)"
    )


def firmware_estimator_command(args) -> list[str]:
    """The options of :func:`add_firmware_estimator_options` in an export's command."""
    if args.estimator is None:
        return []
    if args.estimator == "kalman":
        return ["--sensors", str(args.sensors)]
    return ["--accel-height", repr(args.accel_height)]


def firmware_estimator_files(args, robot, command: str) -> dict[str, str]:
    """The estimator header of --estimator for ``robot`` (file name -> text), or none: the
    options checked here, the header written by
    :func:`twr.firmware.complementary.estimator_files`."""
    if args.estimator is None:
        if args.sensors is not None:
            raise CliError("--sensors is for --estimator kalman: give it too (or drop --sensors)")
        return {}
    if args.control_period is None:
        raise CliError("--estimator needs the control period: give --control-period")
    if args.estimator == "complementary":
        if args.sensors is not None:
            raise CliError("--sensors is for --estimator kalman (complementary: --accel-height)")
        return estimator_files(
            "complementary", robot.params, args.control_period, command,
            accel_height=args.accel_height,
        )  # fmt: skip
    if args.sensors is None or args.accel_height != 0.0:
        raise CliError(
            f"--estimator kalman needs --sensors (one of {[OWN, *INSTRUMENT_PRESETS]}), whose "
            "accelerometer height it uses (not --accel-height)"
        )
    return estimator_files(
        "kalman", robot.params, args.control_period, command,
        instruments=_sensors(args, robot), sensors=args.sensors, motor=_motor(args, robot),
        plant=robot.plant,
    )  # fmt: skip


def hardware_kwargs(args, robot) -> dict:
    """The :func:`twr.simulate` keywords of --motor, --sensors and --estimator for
    ``robot``."""
    if (args.sensors is None) != (args.estimator is None):
        raise CliError("--sensors and --estimator go together: give both (or neither)")
    if args.sensors is not None and args.control_period is None:
        raise CliError("--sensors and --estimator need a sampled controller: give --control-period")
    if args.sensors is not None and args.noise is not None:
        raise CliError("--noise adds noise to the state; --sensors have their own: give one")
    kwargs = {"motor": _motor(args, robot)}
    if args.sensors is not None:
        kwargs["instruments"] = replace(_sensors(args, robot), seed=args.seed)
        kwargs["estimator"] = ESTIMATORS[args.estimator]()
    return kwargs


def hardware_inputs(args, kwargs: dict) -> dict:
    """The hardware of a run as its metrics.json records it."""
    motor = kwargs.get("motor")
    return {
        "motor": args.motor,
        "motor_parameters": None if motor is None else motor.to_dict(),
        "sensors": args.sensors,
        "sensor_settings": (
            None if kwargs.get("instruments") is None else asdict(kwargs["instruments"])
        ),
        "estimator": args.estimator,
        "estimator_settings": (
            None if kwargs.get("estimator") is None else asdict(kwargs["estimator"])
        ),
    }
