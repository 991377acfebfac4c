"""twr: model, controllers, simulation and analysis of two-wheeled self-balancing robots."""

from twr.controllers import ControlStatus, LFBController, LFBGains, LQRController
from twr.params import PRESETS, RobotParams, load_params, preset, save_params
from twr.sim.loop import LoopSpec
from twr.sim.simulate import SimStatus, Trajectory, simulate

__version__ = "0.1.0"

__all__ = [
    "ControlStatus",
    "LFBController",
    "LFBGains",
    "LQRController",
    "LoopSpec",
    "PRESETS",
    "RobotParams",
    "SimStatus",
    "Trajectory",
    "load_params",
    "preset",
    "save_params",
    "simulate",
]
