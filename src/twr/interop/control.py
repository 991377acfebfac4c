"""twr's plant and controllers as python-control systems.

Every system has named signals whose units are listed in :data:`SIGNAL_UNITS` (python-control
keeps names, not units): the plant maps the wheel torque ``T`` (N m) to its state, a
controller maps the state and the speed reference ``xdot_ref`` (m/s) to ``T``, and
:func:`closed_loop` joins them with ``control.interconnect`` by signal name. The functions
called are twr's own (:func:`twr.plants.model.dynamics` and the controllers' laws), so a response of
these systems is a simulation of the same equations as :func:`twr.simulate`.

Signals

==========  ======  ==============================================
name        unit    meaning
==========  ======  ==============================================
x           m       wheel travel (state 0, :mod:`twr.plants.model`)
xdot        m/s     wheel speed
theta       rad     body pitch from the upright, + forward
thetadot    rad/s   body pitch rate
T           N m     total wheel torque (after the optional limit)
xdot_ref    m/s     speed reference
==========  ======  ==============================================
"""

from __future__ import annotations

import control
import numpy as np

from twr.controllers.base import Controller
from twr.controllers.lqr import reduced_linearisation
from twr.params import RobotParams, finite_real, real_array
from twr.plants import get_plant
from twr.plants.model import STATE_NAMES, STATE_SIZE, STATE_UNITS, dynamics, linearise

__all__ = [
    "SIGNAL_UNITS",
    "plant_system",
    "controller_system",
    "closed_loop",
    "linearised_plant",
    "lqr_loop_transfer",
]

#: Unit of every named signal of the systems of this module.
SIGNAL_UNITS: dict[str, str] = {
    **dict(zip(STATE_NAMES, STATE_UNITS, strict=True)),
    "T": "N m",
    "xdot_ref": "m/s",
}


def plant_system(
    params: RobotParams, *, plant: str = "paper", name: str = "plant"
) -> control.NonlinearIOSystem:
    """The nonlinear plant ``plant`` (a key of :data:`twr.plants.PLANTS`: "paper", eqs. 1-2,
    or "reaction", the body feels -T): input ``T`` (N m), states and outputs
    ``x, xdot, theta, thetadot`` (m, m/s, rad, rad/s)."""
    get_plant(plant)  # a bad name is a ValueError naming the choices, before any run

    def update(_t, x, u, _params):
        return dynamics(params, x, u[0], plant=plant)

    def output(_t, x, _u, _params):
        return x

    return control.NonlinearIOSystem(
        update,
        output,
        inputs=["T"],
        outputs=list(STATE_NAMES),
        states=list(STATE_NAMES),
        name=name,
    )


def controller_system(
    controller: Controller, *, torque_limit: float | None = None, name: str = "controller"
) -> control.NonlinearIOSystem:
    """A static twr controller (LFB, LQR or any :class:`~twr.controllers.base.Controller`):
    inputs ``x, xdot, theta, thetadot, xdot_ref``, output ``T`` (N m), clipped to
    ``torque_limit`` (N m) when given.

    Where the LFB law reports its singularity its torque is 0 N m (see
    :class:`~twr.controllers.base.ControlStatus`); :func:`twr.simulate` stops such a member
    instead, so compare responses only where the law stays away from it.
    """
    if torque_limit is not None:
        torque_limit = finite_real(torque_limit, "torque_limit", "N m", positive=True)

    def output(_t, _x, u, _params):
        torque = float(controller(np.asarray(u[:STATE_SIZE]), float(u[STATE_SIZE])).torque)
        if torque_limit is not None:
            torque = min(max(torque, -torque_limit), torque_limit)
        return np.array([torque])

    return control.NonlinearIOSystem(
        None,
        output,
        inputs=[*STATE_NAMES, "xdot_ref"],
        outputs=["T"],
        name=name,
    )


def closed_loop(
    params: RobotParams,
    controller: Controller,
    *,
    torque_limit: float | None = None,
    plant: str = "paper",
    name: str = "closed_loop",
) -> control.InterconnectedSystem:
    """Plant ``plant`` and controller joined by signal name: input ``xdot_ref`` (m/s),
    outputs the state and ``T`` (m, m/s, rad, rad/s, N m)."""
    return control.interconnect(
        [
            plant_system(params, plant=plant),
            controller_system(controller, torque_limit=torque_limit),
        ],
        inputs=["xdot_ref"],
        outputs=[*STATE_NAMES, "T"],
        name=name,
    )


def linearised_plant(
    params: RobotParams, *, plant: str = "paper", name: str = "linearised_plant"
) -> control.StateSpace:
    """The linearisation of ``plant`` at the upright (:func:`twr.plants.model.linearise`) as a
    ``StateSpace``: input ``T`` (N m), the full state as states and outputs."""
    A, B = linearise(params, plant=plant)
    return control.ss(
        A,
        B,
        np.eye(STATE_SIZE),
        np.zeros((STATE_SIZE, 1)),
        inputs=["T"],
        outputs=list(STATE_NAMES),
        states=list(STATE_NAMES),
        name=name,
    )


def lqr_loop_transfer(params: RobotParams, K) -> control.StateSpace:
    """Loop transfer L(s) = K (sI - A)^-1 B of a state feedback T = -K z on
    z = (xdot, theta, thetadot), broken at the torque input (dimensionless: N m per N m);
    its margins are those of the linear loop."""
    A, B = reduced_linearisation(params)
    K = real_array(K, "K").reshape(1, -1)
    if K.shape != (1, A.shape[0]):
        raise ValueError(f"K must hold {A.shape[0]} gains on (xdot, theta, thetadot); got {K!r}")
    return control.ss(A, B, K, np.zeros((1, 1)), inputs=["T_in"], outputs=["T_fb"], name="L")
