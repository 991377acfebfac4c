"""Pole placement on the upright linearisation with a Bessel pole pattern scaled to the
pendulum's unstable pole.

Rule: the closed loop A - B K has the poles of the normalised Bessel filter of order n
(scipy.signal.besselap with norm="mag", whose -3 dB frequency is 1 rad/s) times
omega_0 = ratio * p, p = sqrt(a) the pendulum's unstable pole (1/s, :mod:`.linear_model`),
ratio = 1 by default. n = 4 on the full state (x, xdot, theta, thetadot), which regulates x to
0 (speed reference 0 only), or 3 on (xdot - xdot_ref, theta, thetadot), which tracks a speed.

Why: a right-half-plane pole p asks for a closed-loop bandwidth of at least about p (Astrom and
Murray, Feedback Systems, 2008, chapter 11 on the limits an unstable pole sets); Bessel's
pattern is the one of maximally flat group delay, whose step responses barely overshoot
(Thomson, Proc. IEE 96, 1949), so every mode is damped and none is faster than the bandwidth
needs. The gain is scipy.signal.place_poles (Kautsky, Nichols and Van Dooren, Int. J. Control
41, 1985; exact for one input). The law is T = -K z, a pure function of the state and four
constants.
"""

from __future__ import annotations

import numpy as np
import scipy.signal

from twr.controllers.linear_model import upright_model
from twr.controllers.lqr import LQRController, reduced_linearisation
from twr.params import RobotParams, finite_real
from twr.plants import Plant, get_plant

__all__ = [
    "BESSEL_NORM",
    "bessel_poles",
    "pole_placement_poles",
    "placed_gain",
    "PolePlacementController",
    "design_pole_placement",
]

#: scipy.signal.besselap's normalisation of the pattern: unit -3 dB frequency.
BESSEL_NORM = "mag"

REFERENCE = (
    "Kautsky, Nichols and Van Dooren, Robust pole assignment in linear state feedback, "
    "Int. J. Control 41 (1985) 1129-1155; Bessel pattern: Thomson, Proc. IEE 96 (1949); the "
    "bandwidth an unstable pole asks for: Astrom and Murray, Feedback Systems (2008), ch. 11"
)


def bessel_poles(order: int, cutoff: float) -> np.ndarray:
    """The poles (1/s) of the Bessel filter of ``order`` with -3 dB frequency ``cutoff``
    (rad/s): scipy.signal.besselap(order, norm="mag") scaled by the cutoff."""
    _, poles, _ = scipy.signal.besselap(order, norm=BESSEL_NORM)
    return np.asarray(poles) * cutoff


def pole_placement_poles(
    params: RobotParams,
    plant: str | Plant = "paper",
    *,
    include_position: bool = True,
    ratio: float = 1.0,
) -> np.ndarray:
    """The rule's closed-loop poles (1/s): Bessel of order 4 (3 without position) at
    omega_0 = ``ratio`` times the unstable pole of ``plant``'s linearisation."""
    ratio = finite_real(ratio, "ratio", positive=True)
    p = upright_model(params, plant).unstable_pole
    return bessel_poles(4 if include_position else 3, ratio * p)


def placed_gain(
    params: RobotParams, poles, *, include_position: bool = True, plant: str | Plant = "paper"
) -> np.ndarray:
    """K (n,) with eig(A - B K) = ``poles`` on ``plant``'s reduced linearisation
    (:func:`twr.controllers.lqr.reduced_linearisation`), by scipy.signal.place_poles."""
    A, B = reduced_linearisation(params, include_position, plant)
    return np.asarray(scipy.signal.place_poles(A, B, poles).gain_matrix).reshape(-1)


class PolePlacementController(LQRController):
    """T = -K z with K placed by the Bessel rule (:func:`design_pole_placement`); the
    interface of :class:`twr.controllers.lqr.LQRController`."""

    def __init__(self, params, K, poles, ratio, *, include_position, plant):
        super().__init__(
            params, K, include_position=include_position, name="pole placement", plant=plant
        )
        self.poles = np.asarray(poles)
        self.ratio = ratio
        self.control_period = None

    def describe(self) -> dict:
        """The rule, its reference, the placed poles (1/s) and the gain."""
        return {
            "law": "pole placement, T = -K z",
            "rule": (
                f"Bessel poles of order {len(self.K)} (norm {BESSEL_NORM!r}) at {self.ratio:g} "
                "times the pendulum's unstable pole, placed by scipy.signal.place_poles"
            ),
            "reference": REFERENCE,
            "plant": self.plant.name,
            "include_position": self.include_position,
            "poles_per_s": [[float(p.real), float(p.imag)] for p in self.poles],
            "K": [float(k) for k in self.K],
        }


def design_pole_placement(
    params: RobotParams,
    plant: str | Plant = "paper",
    *,
    include_position: bool = True,
    ratio: float = 1.0,
) -> PolePlacementController:
    """The pole-placement entrant of ``plant``'s linearisation (see the module)."""
    plant = get_plant(plant)
    poles = pole_placement_poles(params, plant, include_position=include_position, ratio=ratio)
    K = placed_gain(params, poles, include_position=include_position, plant=plant)
    return PolePlacementController(
        params, K, poles, float(ratio), include_position=include_position, plant=plant
    )
