"""The cffi calls into libtwr's reaction plant (``twr/twr_reaction.h``): its dynamics and RK4
step, and the LFB law re-derived for it, evaluated at many states (a Python loop: for the
shared vectors' tests, not for speed)."""

from __future__ import annotations

import numpy as np

from twr.controllers.lfb_reaction import LFBReactionController
from twr.params import RobotParams
from twr.plants import PAPER, REACTION, get_plant
from twr.sim.c.binding import _lib, _plant_each, _rows, c_lfb_reaction, ffi
from twr.sim.c.binding import rk4_step as rk4_step_paper
from twr.sim.c.checks import MAX_STEP_S, c_scalar

__all__ = [
    "reaction_dynamics",
    "reaction_rk4_step",
    "rk4_step_of",
    "reaction_control",
    "reaction_lfb_v1",
    "reaction_lfb_in_region",
]


def reaction_dynamics(params: RobotParams, states, torques) -> np.ndarray:
    """``twr_reaction_dynamics`` (the reaction plant) at each (state, torque)."""
    return _plant_each(_lib().twr_reaction_dynamics, params, states, torques)


def reaction_rk4_step(params: RobotParams, states, torques, dt: float) -> np.ndarray:
    """``twr_reaction_rk4_step`` (torque held over the step) at each (state, torque)."""
    return _plant_each(
        _lib().twr_reaction_rk4_step,
        params,
        states,
        torques,
        c_scalar(dt, "dt", "s", positive=True, high=MAX_STEP_S),
    )


def _reaction_each(controller, states, speed_ref, fn, cast):
    c = c_lfb_reaction(controller)
    speed_ref = c_scalar(speed_ref, "speed_ref", "m/s")
    return np.array(
        [cast(fn(c, ffi.new("twr_real[4]", r.tolist()), speed_ref)) for r in _rows(states)]
    )


def reaction_control(controller: LFBReactionController, states, speed_ref: float = 0.0):
    """(torque N m, ControlStatus codes) of ``twr_lfb_reaction_control`` at each state."""
    c, torque = c_lfb_reaction(controller), ffi.new("twr_real *")
    rows = _rows(states)
    speed_ref = c_scalar(speed_ref, "speed_ref", "m/s")
    out_t, out_s = np.empty(len(rows)), np.empty(len(rows), dtype=np.int8)
    for i, row in enumerate(rows):
        state = ffi.new("twr_real[4]", row.tolist())
        out_s[i] = _lib().twr_lfb_reaction_control(c, state, speed_ref, torque)
        out_t[i] = torque[0]
    return out_t, out_s


def reaction_lfb_v1(controller: LFBReactionController, states, speed_ref: float = 0.0):
    """V1 of the reaction law (``twr_lfb_reaction_v1``) at physical states."""
    return _reaction_each(controller, states, speed_ref, _lib().twr_lfb_reaction_v1, float)


def reaction_lfb_in_region(controller: LFBReactionController, states, speed_ref: float = 0.0):
    """The reaction law's Omega_1 monitor (``twr_lfb_reaction_in_region``)."""
    return _reaction_each(controller, states, speed_ref, _lib().twr_lfb_reaction_in_region, bool)


def rk4_step_of(plant, user: str):
    """libtwr's RK4 step of ``plant`` (a name or a :class:`~twr.plants.Plant`):
    ``twr_rk4_step`` or ``twr_reaction_rk4_step``; refused by name, for ``user``, where libtwr
    has no model of the plant."""
    steps = {PAPER.code: rk4_step_paper, REACTION.code: reaction_rk4_step}
    return steps[get_plant(plant).c_code(user)]
