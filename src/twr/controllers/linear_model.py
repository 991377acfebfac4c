"""The numbers of a plant's upright linearisation that the entrants' design rules use, read
once: the pitch and wheel rows of (A, B), the pendulum's unstable pole, the wheel acceleration
per unit of held tilt and the right-half-plane zero of the speed response.

At the upright both planar plants linearise to (:func:`twr.plants.model.linearise`)::

    xddot     = a_v theta + b_v T          (m/s^2)
    thetaddot = a   theta + b   T          (rad/s^2)

(the rows do not depend on x, xdot or thetadot). From them:

- p = sqrt(a), the unstable pole of the pendulum (1/s);
- g_eff = a_v - b_v a / b, the wheel acceleration per radian of a tilt held still (m/s^2/rad:
  g on the paper's plant, where a held tilt needs xddot = g tan theta);
- z = sqrt(-b g_eff / b_v), the right-half-plane zero of the wheel speed's response to a
  tilt command (1/s): v = g_eff (1 - s^2/z^2) / s * theta when the pitch follows its command.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from twr.params import RobotParams
from twr.plants import Plant, get_plant
from twr.plants.model import THETA, THETADOT, XDOT, linearise

__all__ = ["UprightModel", "upright_model"]


@dataclass(frozen=True)
class UprightModel:
    """The upright linearisation's pitch and wheel rows (SI, see the module)."""

    a: float
    b: float
    a_v: float
    b_v: float

    @property
    def unstable_pole(self) -> float:
        """p = sqrt(a), 1/s."""
        return math.sqrt(self.a)

    @property
    def g_eff(self) -> float:
        """Wheel acceleration per radian of held tilt, m/s^2/rad."""
        return self.a_v - self.b_v * self.a / self.b

    @property
    def speed_zero(self) -> float:
        """The right-half-plane zero of the speed's response to a tilt command, 1/s."""
        return math.sqrt(-self.b * self.g_eff / self.b_v)

    @property
    def speed_mix(self) -> float:
        """b_v / b (m/rad): xdot - (b_v / b) thetadot is the combination the torque does not
        drive (its derivative is g_eff theta)."""
        return self.b_v / self.b


def upright_model(params: RobotParams, plant: str | Plant = "paper") -> UprightModel:
    """The :class:`UprightModel` of ``plant``'s linearisation for the robot ``params``.

    Raises
    ------
    ValueError
        When the linearisation is not that of an inverted pendulum with a right-half-plane
        zero (a <= 0, b = 0 or -b g_eff / b_v <= 0): the design rules built on it do not
        apply, and the message says which number fails.
    """
    A, B = linearise(params, get_plant(plant))
    model = UprightModel(
        a=float(A[THETADOT, THETA]),
        b=float(B[THETADOT, 0]),
        a_v=float(A[XDOT, THETA]),
        b_v=float(B[XDOT, 0]),
    )
    if not (model.a > 0 and model.b != 0 and model.b_v != 0):
        raise ValueError(
            f"the upright linearisation has a = {model.a:g} 1/s^2, b = {model.b:g} and "
            f"b_v = {model.b_v:g}: the entrants' design rules need an unstable pendulum (a > 0) "
            "driven by the torque (b, b_v nonzero)"
        )
    if not -model.b * model.g_eff / model.b_v > 0:
        raise ValueError(
            f"the speed response has no real right-half-plane zero (-b g_eff / b_v = "
            f"{-model.b * model.g_eff / model.b_v:g} 1/s^2): the design rules do not apply"
        )
    return model
