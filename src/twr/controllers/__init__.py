"""Controllers: pure control laws plus thin classes holding their gains."""

from twr.controllers.base import Controller, ControlOutput, ControlStatus
from twr.controllers.lfb import LFBController, LFBGains
from twr.controllers.lqr import LQRController

__all__ = [
    "ControlOutput",
    "ControlStatus",
    "Controller",
    "LFBController",
    "LFBGains",
    "LQRController",
]
