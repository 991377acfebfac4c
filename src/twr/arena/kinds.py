"""The perturbation kinds of the robustness score and their grids (full and quick).

Each kind is a grid of points; a point is a small JSON-able dict, and :func:`point_label`
says it in words. How a point becomes a run is :mod:`twr.arena.runs`. The scales are the
robot's own, so one grid fits the paper's 43 kg robot and the 1.4 kg hobby robot: torque
noise in units of M g r (N m), pushes in units of (M + m) sqrt(g l) (N s).
"""

from __future__ import annotations

from dataclasses import dataclass

from twr.arena.protocol import Sizes

__all__ = ["Kind", "KINDS", "KIND_NAMES", "MODEL_PARAMETERS", "points", "point_label"]

#: The robot parameters the model-error kind moves, one at a time.
MODEL_PARAMETERS = ("M", "Ip", "l", "r", "I")


@dataclass(frozen=True)
class Kind:
    """A perturbation kind: its ``name``, what it varies (``title``), and the values of its
    grid, full and quick."""

    name: str
    title: str
    values: tuple
    quick_values: tuple
    #: Whether each run starts upright at rest (the disturbance is the test) instead of at
    #: the protocol's start tilt.
    upright_start: bool = False


KINDS: tuple[Kind, ...] = (
    Kind(
        "model",
        "model error: M, Ip, l, r, I each times a factor (the law designed for the nominal "
        "robot runs on the perturbed one)",
        (0.5, 0.75, 1.25, 1.5),
        (0.5, 1.5),
    ),
    Kind(
        "sensor_noise",
        "sensor noise: the MPU-6050-class gyro and accelerometer (noise, bias, bias walk) "
        "times a factor, 1920-count encoders, through the Kalman filter",
        (1.0, 2.0, 5.0, 10.0),
        (1.0, 5.0),
    ),
    Kind(
        "torque_noise",
        "torque noise: white Gaussian noise on the law's torque at each sample, std in "
        "units of M g r",
        (0.02, 0.05, 0.1, 0.2),
        (0.05, 0.2),
    ),
    Kind(
        "delay",
        "transport delay: control periods (5 ms each) from measurement to torque",
        (1, 2, 4, 8),
        (1, 4),
    ),
    Kind(
        "motor",
        "the motor's response: the robot's DC motors and driver at supply voltages (V) x "
        "current limits (fractions of the motor's own)",
        tuple((v, f) for v in (6.0, 7.4, 9.0, 12.0) for f in (0.5, 1.0)),
        ((6.0, 1.0), (12.0, 1.0)),
    ),
    Kind(
        "push",
        "pushes: a horizontal impulse at the centre of mass at t = 0.5 s, in units of "
        "(M + m) sqrt(g l), from upright",
        (0.1, 0.2, 0.4, 0.8),
        (0.4,),
        upright_start=True,
    ),
    Kind(
        "slope",
        "slopes: the floor inclined by an angle (deg, rising forward), from upright",
        (1.0, 2.0, 5.0, 10.0),
        (2.0,),
        upright_start=True,
    ),
    Kind(
        "friction",
        "floor friction: Coulomb wheel slip (twr's slip model, the law evaluated "
        "continuously) at friction coefficients mu",
        (0.2, 0.4, 0.8, 1.2),
        (0.3, 1.0),
    ),
)

#: Kind names in the order of the scores.
KIND_NAMES = tuple(k.name for k in KINDS)
_BY_NAME = {k.name: k for k in KINDS}


def points(kind: str, size: Sizes) -> list[dict]:
    """The grid of ``kind`` at the arena's size: a list of JSON-able points."""
    k = _BY_NAME[kind]
    values = (k.quick_values if size.quick else k.values)[: size.grid_values]
    if kind == "model":
        return [{"parameter": p, "factor": f} for p in MODEL_PARAMETERS for f in values]
    if kind == "motor":
        return [{"supply_V": v, "current_fraction": f} for v, f in values]
    return [{"value": v} for v in values]


_UNITS = {
    "sensor_noise": "x MPU-6050",
    "torque_noise": "M g r",
    "delay": "periods",
    "push": "(M+m) sqrt(g l)",
    "slope": "deg",
    "friction": "mu",
}


def point_label(kind: str, point: dict) -> str:
    """A grid point in words, as the output shows it."""
    if kind == "model":
        return f"{point['parameter']} x{point['factor']:g}"
    if kind == "motor":
        return f"{point['supply_V']:g} V, {point['current_fraction']:g} x current limit"
    return f"{point['value']:g} {_UNITS[kind]}"
