"""Controllers: pure control laws plus thin classes holding their gains."""

from .base import Controller, ControlOutput, ControlStatus
from .lfb import LFBController, LFBGains
from .lqr import LQRController

__all__ = [
    "ControlOutput",
    "ControlStatus",
    "Controller",
    "LFBController",
    "LFBGains",
    "LQRController",
]
