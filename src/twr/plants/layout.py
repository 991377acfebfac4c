"""The state and input layout of the planar plants, declared once (the table is in the
docstring of :mod:`twr.plants.model`, which re-exports these names)."""

from __future__ import annotations

__all__ = [
    "X",
    "XDOT",
    "THETA",
    "THETADOT",
    "STATE_SIZE",
    "STATE_NAMES",
    "STATE_UNITS",
    "INPUT_NAMES",
    "INPUT_UNITS",
]

X, XDOT, THETA, THETADOT = 0, 1, 2, 3
STATE_SIZE = 4
STATE_NAMES = ("x", "xdot", "theta", "thetadot")
STATE_UNITS = ("m", "m/s", "rad", "rad/s")
#: The one input: the total wheel torque T of both motors.
INPUT_NAMES = ("T",)
INPUT_UNITS = ("N m",)
