"""What a plant is: :class:`Plant`, a frozen record of everything the rest of twr asks of a
model of motion, by name.

A plant gives its accelerations; every other piece (linearisation, normalised form, PFL,
power, holding torque, the closed-form pieces of the friction bound, the body's share of the
motor torque, the libtwr code) is optional. A piece a plant lacks is a function that raises a
``ValueError`` naming the plant and the piece, so that no caller falls back on the paper's
formulas for a plant that is not the paper's.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field, fields
from typing import Protocol

import numpy as np

from twr.plants.layout import INPUT_NAMES, INPUT_UNITS, STATE_NAMES, STATE_UNITS

__all__ = ["Accelerations", "Plant", "PIECES"]


class Accelerations(Protocol):
    """Wheel and pitch accelerations (m/s^2, rad/s^2) at the pitch theta (rad), pitch rate
    thetadot (rad/s) and total wheel torque T (N m)."""

    def __call__(
        self, params, theta: np.ndarray, thetadot: np.ndarray, torque: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]: ...


#: The optional pieces of a plant and what each is, as a refusal names it.
PIECES = {
    "linearise": "linearisation at the upright",
    "normalised_accelerations": "normalised form",
    "pfl_input": "partial feedback linearisation",
    "pfl_accelerations": "partial feedback linearisation",
    "power": "power of the motor torque",
    "holding_torque": "holding torque",
    "rest_pieces": "closed-form friction bound",
}


def _refusal(name: str, piece: str) -> Callable:
    def refuse(*_args, **_kwargs):
        raise ValueError(f"the plant {name!r} has no {PIECES[piece]} ({piece})")

    refuse.__name__ = f"no_{piece}"
    return refuse


@dataclass(frozen=True, eq=False)
class Plant:
    """A model of motion of the robot; the numbers it runs on are a ``RobotParams``.

    Each function takes the ``RobotParams`` first; angles in rad, rates in rad/s, torque the
    total wheel torque T in N m, normalised quantities as in :mod:`twr.plants.model`.

    Attributes
    ----------
    name : str
        The name a robot file, a scenario and the command line give (``--plant``).
    summary : str
        One line saying what the model is.
    accelerations : (params, theta, thetadot, torque) -> (xddot, thetaddot)
        m/s^2 and rad/s^2.
    code : int or None
        Its value of libtwr's ``twr_plant_kind`` (twr/twr.h); None when the C library has no
        model of it (the C engine and the export refuse it by name).
    body_reaction : float or None
        eps of ``M l c xddot + (M l^2 + Ip) thetaddot - M g l s = -eps T``: the share of the
        motor torque the body feels back (0 paper, 1 reaction); None for a plant not of that
        form (the slip model and the MuJoCo model refuse it).
    state_names, state_units, input_names, input_units : tuple of str
        Its state and input layout.
    linearise : (params) -> (A, B)
        Jacobians at the upright (A 4x4 per second, B 4x1 per N m second).
    normalised_accelerations : (params, theta, thetap, u) -> (q'', theta'')
        The normalised form (tau = t sqrt(g/l), u = T / (M g r)).
    pfl_input, pfl_accelerations : (params, theta, thetap, v) -> u, (q'', theta'')
        The partial feedback linearisation q'' = v.
    power : (params, xdot, thetadot, torque) -> W
        Mechanical power the motor torque puts in.
    holding_torque : (params, theta) -> N m
        Torque that holds the body still at a constant tilt.
    rest_pieces : (params, theta) -> (J, K)
        At thetadot = 0 and thetaddot = -alpha: xddot = (M g l s + alpha J) / K, the pieces
        of the closed-form friction bound (docs/reaction-plant.md, 7).
    slope : float
        Inclination of the floor it runs on, rad (+ rising forward); 0 for a flat floor.
        A plant on a slope is made by :func:`twr.plants.slope.on_slope`.
    """

    name: str
    summary: str
    accelerations: Accelerations
    code: int | None = None
    body_reaction: float | None = None
    state_names: tuple[str, ...] = STATE_NAMES
    state_units: tuple[str, ...] = STATE_UNITS
    input_names: tuple[str, ...] = INPUT_NAMES
    input_units: tuple[str, ...] = INPUT_UNITS
    linearise: Callable | None = None
    normalised_accelerations: Callable | None = None
    pfl_input: Callable | None = None
    pfl_accelerations: Callable | None = None
    power: Callable | None = None
    holding_torque: Callable | None = None
    rest_pieces: Callable | None = None
    slope: float = 0.0
    missing: frozenset[str] = field(init=False, default=frozenset())

    def __post_init__(self):
        if not (isinstance(self.name, str) and self.name):
            raise ValueError(f"plant name must be a non-empty string; got {self.name!r}")
        if len(self.state_names) != len(self.state_units):
            raise ValueError(f"plant {self.name!r}: one unit per state name")
        if len(self.input_names) != len(self.input_units):
            raise ValueError(f"plant {self.name!r}: one unit per input name")
        missing = set()
        for f in fields(self):
            if f.name in PIECES and getattr(self, f.name) is None:
                object.__setattr__(self, f.name, _refusal(self.name, f.name))
                missing.add(f.name)
        object.__setattr__(self, "missing", frozenset(missing))

    @property
    def state_size(self) -> int:
        """Length of its state vector."""
        return len(self.state_names)

    @property
    def input_size(self) -> int:
        """Number of its inputs."""
        return len(self.input_names)

    def has(self, piece: str) -> bool:
        """Whether the plant gives ``piece`` (a key of :data:`PIECES`, ``"c"`` for a libtwr
        model, ``"body_reaction"``)."""
        if piece == "c":
            return self.code is not None
        if piece == "body_reaction":
            return self.body_reaction is not None
        if piece not in PIECES:
            raise ValueError(f"plant piece must be one of {sorted(PIECES)}; got {piece!r}")
        return piece not in self.missing

    def require(self, piece: str, user: str) -> None:
        """A ``ValueError`` naming the plant when it lacks ``piece`` that ``user`` needs."""
        if not self.has(piece):
            what = {
                "c": "model in libtwr",
                "body_reaction": "form of eqs. 1-2 with a body torque -eps T",
            }.get(piece, PIECES.get(piece))
            raise ValueError(
                f"{user} needs a plant with a {what}; the plant {self.name!r} has none"
            )

    def c_code(self, user: str) -> int:
        """Its libtwr code (``twr_plant_kind``), a ``ValueError`` naming it when it has none."""
        self.require("c", user)
        return self.code

    def __repr__(self) -> str:
        return f"Plant({self.name!r})"
