"""Energy shaping by the method of controlled Lagrangians for the cart-pendulum, mapped
through the wheel: kinetic shaping (Bloch, Leonard and Marsden, IEEE TAC 45, 2000), potential
shaping of the position (Bloch, Chang, Leonard and Marsden, IEEE TAC 46, 2001) and damping
injection on the closed loop's passive output.

Mapping. On the paper's plant the robot is a cart-pendulum exactly: cart mass M + m + I/r^2,
pendulum M, l, Ip, cart force T/r (eq. 2 divided by r). In the normalised variables of
:mod:`twr.plants.model` with the wheel acceleration q'' = v as the input (the plant's partial
feedback linearisation) the pendulum obeys (1+a) theta'' = sin theta - v cos theta. On the
reaction plant the same v is realised by that plant's PFL (q'' = v exactly), but the law keeps
the paper's pitch equation: it assumes the body's reaction -T does not change the pendulum
(true for r/l -> 0); the tests measure what it does to the two robots.

Closed loop (derived here; tests/test_entrant_rules.py checks it symbolically). Matching the
closed-loop Lagrangian with kinetic matrix [[m_a, kappa c], [kappa c, 1]] on (theta', e),
e = q' - q'_ref, to the plant gives m_a = kappa^2 c^2 + lambda (1 + a - kappa c^2) with
lambda a constant and the potential U = lambda (cos theta - 1) + eps/2 (q + (kappa - lambda)
sin theta)^2. The closed-loop energy

    E = 1/2 (m_a theta'^2 + 2 kappa c theta' e + e^2) + U

is positive definite for lambda < 0, eps >= 0 and |theta| < theta_tilde = arccos(sqrt((1+a)/
kappa)) (kappa > 1 + a), and the law

    v0 = (kappa s (theta'^2 - c/(1+a)) - eps (q + (kappa - lambda) s)) (1+a) / (1 + a - kappa c^2)
    y  = (m_a theta' + kappa c e)(-c/(1+a)) + kappa c theta' + e          (passive output)
    v  = v0 - k_d y

makes dE/dtau = -k_d y^2. With ``include_position`` (default) eps > 0 regulates x to 0 (speed
reference 0 only); without it eps = 0 and e carries the speed reference.

Rule. The linearised loop, times -(1 + a - kappa), has the characteristic polynomial
D s^4 + beta L s^3 + (eps L + 1) s^2 + beta s + eps with D = kappa - 1 - a, L = D - lambda,
beta = k_d D^2/(1+a)^2 (D s^3 + beta L s^2 + s + beta without position). Its four parameters
place it at the Bessel pattern of :mod:`.pole_placement` at omega_0 = ratio p (normalised:
times sqrt(l/g)): D = 1/(omega_0^2 sigma), sigma = c2 - c0 c3/c1 of the pattern, beta = D c1,
L = c3/c1, eps = D c0 (without position D = 1/c1, beta = D c0, L = c2/c0). So the same linear
loop as the pole-placement entrant, and the region theta_tilde follows from kappa. The law is
a pure function of the state and four constants (:func:`energy_law_v`).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np
import scipy.optimize

from twr.controllers.base import ControlOutput, ControlStatus, nonfinite_guard
from twr.controllers.lfb import DEFAULT_SINGULAR_GUARD
from twr.controllers.linear_model import upright_model
from twr.controllers.pole_placement import bessel_poles
from twr.params import RobotParams, finite_real
from twr.plants import Plant, get_plant
from twr.plants.model import THETA, THETADOT, XDOT, X

__all__ = [
    "EnergyShapingGains",
    "closed_loop_mass",
    "closed_loop_energy",
    "passive_output",
    "energy_law_v",
    "design_energy_gains",
    "EnergyShapingController",
    "design_energy_shaping",
]

REFERENCE = (
    "Bloch, Leonard and Marsden, Controlled Lagrangians and the stabilization of mechanical "
    "systems I, IEEE TAC 45 (2000) 2253-2270; Bloch, Chang, Leonard and Marsden, ... II: "
    "potential shaping, IEEE TAC 46 (2001) 1556-1571; Ortega, Spong, Gomez-Estern and "
    "Blankenstein, IEEE TAC 47 (2002) 1218-1233 (the same loop as an IDA-PBC)"
)


@dataclass(frozen=True)
class EnergyShapingGains:
    """The law's constants (dimensionless, normalised time): kappa (> 1 + a), lam (< 0), eps
    (>= 0, 0 without position), kd (> 0), and a = Ip / (M l^2) of the design."""

    kappa: float
    lam: float
    eps: float
    kd: float
    a: float

    @property
    def theta_tilde(self) -> float:
        """arccos(sqrt((1+a)/kappa)), rad: E is positive definite and the law defined inside."""
        return math.acos(math.sqrt((1.0 + self.a) / self.kappa))

    @property
    def certified_level(self) -> float:
        """The level c of the certified set {E < c}: the least E on |theta| = theta_tilde,
        lambda (cos theta_tilde - 1) (the kinetic part is 0 at rest and the position part
        at q = -(kappa - lambda) sin theta), so E, which does not rise, keeps the state inside."""
        return self.lam * (math.cos(self.theta_tilde) - 1.0)

    def certified_rest_tilt(self) -> float:
        """The largest tilt (rad) from which a start at rest (x = 0, xdot = xdot_ref) lies in
        the certified set."""

        def excess(theta):
            return float(closed_loop_energy(0.0, 0.0, theta, 0.0, self)) - self.certified_level

        return float(scipy.optimize.brentq(excess, 0.0, self.theta_tilde, xtol=1e-12))


def closed_loop_mass(theta, g: EnergyShapingGains):
    """m_a = kappa^2 c^2 + lambda (1 + a - kappa c^2)."""
    c = np.cos(theta)
    return g.kappa**2 * c * c + g.lam * (1.0 + g.a - g.kappa * c * c)


def closed_loop_energy(q, e, theta, thetap, g: EnergyShapingGains):
    """E of the module (dimensionless): q = x/l, e = q' - q'_ref, theta' = dtheta/dtau."""
    c, s = np.cos(theta), np.sin(theta)
    kinetic = 0.5 * (closed_loop_mass(theta, g) * thetap**2 + 2 * g.kappa * c * thetap * e + e * e)
    return kinetic + g.lam * (c - 1.0) + 0.5 * g.eps * (q + (g.kappa - g.lam) * s) ** 2


def passive_output(e, theta, thetap, g: EnergyShapingGains):
    """y = (m_a theta' + kappa c e)(-c/(1+a)) + kappa c theta' + e: dE/dtau = y (v - v0)."""
    c = np.cos(theta)
    momentum = closed_loop_mass(theta, g) * thetap + g.kappa * c * e
    return -momentum * c / (1.0 + g.a) + g.kappa * c * thetap + e


def energy_law_v(q, e, theta, thetap, g: EnergyShapingGains):
    """v = v0 - k_d y, the normalised wheel acceleration command (no guard)."""
    c, s = np.cos(theta), np.sin(theta)
    a = g.a
    shaped = g.kappa * s * (thetap**2 - c / (1.0 + a)) - g.eps * (q + (g.kappa - g.lam) * s)
    v0 = shaped * (1.0 + a) / (1.0 + a - g.kappa * c * c)
    return v0 - g.kd * passive_output(e, theta, thetap, g)


def design_energy_gains(
    params: RobotParams,
    plant: str | Plant = "paper",
    *,
    include_position: bool = True,
    ratio: float = 1.0,
) -> EnergyShapingGains:
    """The rule of the module: the linearised loop at the Bessel pattern, omega_0 = ``ratio``
    times the unstable pole of ``plant``'s linearisation."""
    ratio = finite_real(ratio, "ratio", positive=True)
    a = params.a
    order = 4 if include_position else 3
    omega = ratio * upright_model(params, plant).unstable_pole * params.time_scale
    c = np.real(np.poly(bessel_poles(order, omega)))  # monic, highest power first
    if include_position:
        c3, c2, c1, c0 = c[1:]
        D = 1.0 / (c2 - c0 * c3 / c1)
        beta, L, eps = D * c1, c3 / c1, D * c0
    else:
        c2, c1, c0 = c[1:]
        D = 1.0 / c1
        beta, L, eps = D * c0, c2 / c0, 0.0
    gains = EnergyShapingGains(
        kappa=1.0 + a + D, lam=D - L, eps=eps, kd=beta * (1.0 + a) ** 2 / D**2, a=a
    )
    if not gains.lam < 0:  # a stable pattern always gives lambda < 0 (its Hurwitz conditions)
        raise ValueError(f"the pattern gives lambda = {gains.lam:g} >= 0: no energy minimum")
    return gains


class EnergyShapingController:
    """The energy-shaping law as a controller: physical state in, the torque that realises the
    wheel acceleration v through ``plant``'s PFL out. SINGULAR where |1 + a - kappa cos^2| is
    below ``singular_guard`` (the law's denominator, zero at theta_tilde)."""

    def __init__(
        self,
        params: RobotParams,
        gains: EnergyShapingGains,
        *,
        include_position: bool = True,
        plant="paper",
        singular_guard: float = DEFAULT_SINGULAR_GUARD,
    ) -> None:
        self.params, self.gains = params, gains
        self.include_position = bool(include_position)
        self.plant = get_plant(plant)
        self.singular_guard = finite_real(singular_guard, "singular_guard", positive=True)
        self.name = "energy shaping"
        self.control_period = None

    def describe(self) -> dict:
        """The rule, its reference, the constants and the region."""
        return {
            "law": "controlled Lagrangian (kinetic + potential shaping) with damping injection",
            "rule": (
                "the linearised loop at the Bessel pattern of the pole-placement entrant; "
                "the region |theta| < theta_tilde follows from kappa"
            ),
            "reference": REFERENCE,
            "plant": self.plant.name,
            "include_position": self.include_position,
            **{k: float(v) for k, v in asdict(self.gains).items()},
            "theta_tilde_deg": math.degrees(self.gains.theta_tilde),
            "certified_level": self.gains.certified_level,
            "certified_rest_tilt_deg": math.degrees(self.gains.certified_rest_tilt()),
        }

    def _normalised(self, state, speed_ref):
        p = self.params
        state = np.asarray(state, dtype=float)
        if self.include_position and speed_ref != 0.0:
            raise ValueError("the energy-shaping law with position needs speed_ref = 0 m/s")
        q = state[..., X] / p.l if self.include_position else np.zeros(state.shape[:-1])
        e = (state[..., XDOT] - speed_ref) / p.speed_scale
        return state, q, e, state[..., THETA], state[..., THETADOT] * p.time_scale

    def __call__(self, state, speed_ref: float = 0.0) -> ControlOutput:
        p, g = self.params, self.gains
        state, q, e, theta, thetap = self._normalised(state, speed_ref)
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            c = np.cos(theta)
            singular = np.abs(1.0 + g.a - g.kappa * c * c) < self.singular_guard
            v = energy_law_v(q, e, theta, thetap, g)
            u = self.plant.pfl_input(p, theta, thetap, v)
        torque = np.where(singular, 0.0, u * p.torque_scale)
        status = np.where(singular, ControlStatus.SINGULAR, ControlStatus.OK)
        torque, status = nonfinite_guard(state, torque, status)
        return ControlOutput(torque=torque, status=status.astype(np.int8))

    def lyapunov(self, state, speed_ref: float = 0.0):
        """The closed-loop energy E (dimensionless)."""
        _, q, e, theta, thetap = self._normalised(state, speed_ref)
        with np.errstate(invalid="ignore", over="ignore"):
            return closed_loop_energy(q, e, theta, thetap, self.gains)


def design_energy_shaping(
    params: RobotParams,
    plant: str | Plant = "paper",
    *,
    include_position: bool = True,
    ratio: float = 1.0,
    singular_guard: float = DEFAULT_SINGULAR_GUARD,
) -> EnergyShapingController:
    """The energy-shaping entrant (see the module)."""
    gains = design_energy_gains(params, plant, include_position=include_position, ratio=ratio)
    return EnergyShapingController(
        params, gains, include_position=include_position, plant=plant,
        singular_guard=singular_guard,
    )  # fmt: skip
