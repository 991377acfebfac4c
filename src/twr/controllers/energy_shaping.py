"""Energy shaping by the method of controlled Lagrangians, derived for both planar plants:
kinetic shaping (Bloch, Leonard and Marsden, IEEE TAC 45, 2000), potential shaping of the
position (Bloch, Chang, Leonard and Marsden, IEEE TAC 46, 2001) and damping injection on the
closed loop's passive output.

Plant. On the paper's plant the robot is a cart-pendulum (cart mass M + m + I/r^2, pendulum
M, l, Ip, cart force T/r: eq. 2 divided by r). In the normalised variables of
:mod:`twr.plants.model`, with the wheel acceleration q'' = v as the input (the plant's own
partial feedback linearisation realises it exactly), the pitch of either plant obeys

    D theta'' = s (1 + rho theta'^2) - n v,   n = c + rho e,  D = 1 + a + rho c,

with c = cos theta, s = sin theta, e = 1 + delta + b and rho = eps_body r/l: 0 on the paper's
plant (eq. 8), r/l on the reaction plant (docs/reaction-plant.md; the body feels -T).

Closed loop (derived here; tests/test_entrant_rules.py checks it symbolically). Matching a
closed-loop Lagrangian with kinetic matrix [[m_a, m_b], [m_b, 1]] on (theta', e), e = q' -
q'_ref, to the plant with a constant multiplier lambda needs m_b = kappa n - rho (then the
theta'^2 terms match), m_a = m_b^2 + lambda (D - n m_b), and the potential

    U = lambda (cos theta - 1) + eps/2 (q + h)^2,  h = (kappa - lambda)(sin theta + rho e theta)
                                                        - rho theta.

The closed-loop energy E = 1/2 (m_a theta'^2 + 2 m_b theta' e + e^2) + U is positive definite
for lambda < 0, eps >= 0 and D - n m_b < 0, which holds for |theta| < theta_tilde (the first
root of D - n m_b, at most 90 degrees), and the law

    v0 = -(m_b s (1 + rho theta'^2)/D - kappa s theta'^2 + eps (q + h)) D / (D - n m_b)
    y  = (m_a theta' + m_b e)(-n/D) + m_b theta' + e                      (passive output)
    v  = v0 - k_d y

makes dE/dtau = -k_d y^2. With ``include_position`` (default) eps > 0 regulates x to 0 (speed
reference 0 only); without it eps = 0 and e carries the speed reference. At rho = 0 the
kinetic shaping is the conservative part of the paper's LFB law (its W is the momentum here).

Rule. With n0 = 1 + rho e, D0 = 1 + a + rho, G = kappa n0^2 - (1 + a + 2 rho + rho^2 e) > 0 and
L = G - lambda n0^2, the linearised loop has the monic characteristic polynomial

    s^4 + (k_d G L / D0^2) s^3 + ((eps L + 1)/G) s^2 + (k_d G / D0^2) s + eps/G

(s^3 + (k_d G L/D0^2) s^2 + s/G + k_d G/D0^2 without position). Its four constants place it at
the Bessel pattern of :mod:`.pole_placement` at omega_0 = ratio p (normalised: times sqrt(l/g)),
coefficients c3..c0: L = c3/c1, G = 1/(c2 - c0 c3/c1), k_d = c1 D0^2/G, eps = c0 G (without
position: G = 1/c1, L = c2/c0, k_d = c0 D0^2/G). So the same linear loop as the pole-placement
entrant, on either plant; the region theta_tilde follows from kappa. The law is a pure
function of the state and six constants (:func:`energy_law_v`).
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
    "plant_groups",
    "coupling",
    "closed_loop_mass",
    "closed_loop_energy",
    "passive_output",
    "energy_law_v",
    "design_energy_gains",
    "EnergyShapingController",
    "design_energy_shaping",
]

#: Tilt at which the body is on the floor, rad: the region never extends past it.
FLOOR = math.pi / 2

REFERENCE = (
    "Bloch, Leonard and Marsden, Controlled Lagrangians and the stabilization of mechanical "
    "systems I, IEEE TAC 45 (2000) 2253-2270; Bloch, Chang, Leonard and Marsden, ... II: "
    "potential shaping, IEEE TAC 46 (2001) 1556-1571; Ortega, Spong, Gomez-Estern and "
    "Blankenstein, IEEE TAC 47 (2002) 1218-1233 (the same loop as an IDA-PBC)"
)


def plant_groups(params: RobotParams, plant: str | Plant) -> tuple[float, float, float]:
    """(a, e, rho) of the pitch equation of ``plant``: rho = eps_body r / l, where eps_body is
    the plant's share of the torque on the body (0 paper, 1 reaction)."""
    plant = get_plant(plant)
    plant.require("body_reaction", "the energy-shaping law")
    return params.a, 1.0 + params.delta + params.b, plant.body_reaction * params.r / params.l


@dataclass(frozen=True)
class EnergyShapingGains:
    """The law's constants (dimensionless, normalised time): kappa, lam (< 0), eps (>= 0, 0
    without position), kd (> 0), and the plant's groups a, e, rho of the design."""

    kappa: float
    lam: float
    eps: float
    kd: float
    a: float
    e: float
    rho: float

    def shaping_margin(self, theta):
        """D - n m_b (negative inside the region, 0 at theta_tilde: the law's denominator)."""
        c = np.cos(theta)
        n = c + self.rho * self.e
        return 1.0 + self.a + self.rho * c - n * coupling(theta, self)

    @property
    def theta_tilde(self) -> float:
        """The first tilt (rad) where D - n m_b = 0, at most 90 degrees: E is positive definite
        and the law defined inside. D - n m_b = 1 + a + 2 rho c + rho^2 e - kappa n^2, a
        quadratic in c whose larger root it is."""
        qa = self.kappa
        qb = 2.0 * self.rho * (self.kappa * self.e - 1.0)
        qc = self.kappa * self.rho**2 * self.e**2 - (1.0 + self.a) - self.rho**2 * self.e
        disc = qb * qb - 4.0 * qa * qc
        root = (-qb + math.sqrt(disc)) / (2.0 * qa) if disc >= 0 else -2.0
        return min(math.acos(root), FLOOR) if -1.0 < root < 1.0 else FLOOR

    @property
    def certified_level(self) -> float:
        """The level c of the certified set {E < c}: the least E on |theta| = theta_tilde,
        lambda (cos theta_tilde - 1) (the kinetic part is 0 at rest and the position part at
        q = -h), so E, which does not rise, keeps the state inside."""
        return self.lam * (math.cos(self.theta_tilde) - 1.0)

    def certified_rest_tilt(self) -> float:
        """The largest tilt (rad) from which a start at rest (x = 0, xdot = xdot_ref) lies in
        the certified set."""

        def excess(theta):
            return float(closed_loop_energy(0.0, 0.0, theta, 0.0, self)) - self.certified_level

        if excess(self.theta_tilde) <= 0.0:
            return self.theta_tilde
        return float(scipy.optimize.brentq(excess, 0.0, self.theta_tilde, xtol=1e-12))


def coupling(theta, g: EnergyShapingGains):
    """m_b = kappa (c + rho e) - rho, the closed loop's kinetic coupling of theta' and e."""
    return g.kappa * (np.cos(theta) + g.rho * g.e) - g.rho


def closed_loop_mass(theta, g: EnergyShapingGains):
    """m_a = m_b^2 + lambda (D - n m_b)."""
    return coupling(theta, g) ** 2 + g.lam * g.shaping_margin(theta)


def _position_shift(theta, g: EnergyShapingGains):
    """h = (kappa - lambda)(sin theta + rho e theta) - rho theta (q + h is the shaped position)."""
    return (g.kappa - g.lam) * (np.sin(theta) + g.rho * g.e * theta) - g.rho * theta


def closed_loop_energy(q, e, theta, thetap, g: EnergyShapingGains):
    """E of the module (dimensionless): q = x/l, e = q' - q'_ref, theta' = dtheta/dtau."""
    m_b = coupling(theta, g)
    kinetic = 0.5 * (closed_loop_mass(theta, g) * thetap**2 + 2 * m_b * thetap * e + e * e)
    shifted = q + _position_shift(theta, g)
    return kinetic + g.lam * (np.cos(theta) - 1.0) + 0.5 * g.eps * shifted**2


def passive_output(e, theta, thetap, g: EnergyShapingGains):
    """y = (m_a theta' + m_b e)(-n/D) + m_b theta' + e: dE/dtau = y (v - v0)."""
    c = np.cos(theta)
    m_b = coupling(theta, g)
    momentum = closed_loop_mass(theta, g) * thetap + m_b * e
    return -momentum * (c + g.rho * g.e) / (1.0 + g.a + g.rho * c) + m_b * thetap + e


def energy_law_v(q, e, theta, thetap, g: EnergyShapingGains):
    """v = v0 - k_d y, the normalised wheel acceleration command (no guard)."""
    c, s = np.cos(theta), np.sin(theta)
    D = 1.0 + g.a + g.rho * c
    drive = coupling(theta, g) * s * (1.0 + g.rho * thetap**2) / D - g.kappa * s * thetap**2
    v0 = -(drive + g.eps * (q + _position_shift(theta, g))) * D / g.shaping_margin(theta)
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
    a, e, rho = plant_groups(params, plant)
    omega = ratio * upright_model(params, plant).unstable_pole * params.time_scale
    c = np.real(np.poly(bessel_poles(4 if include_position else 3, omega)))  # monic
    if include_position:
        c3, c2, c1, c0 = c[1:]
        G, L = 1.0 / (c2 - c0 * c3 / c1), c3 / c1
        kd_scaled, eps = c1, c0 * G  # kd_scaled = k_d G / D0^2
    else:
        c2, c1, c0 = c[1:]
        G, L = 1.0 / c1, c2 / c0
        kd_scaled, eps = c0, 0.0
    n0, d0 = 1.0 + rho * e, 1.0 + a + rho
    gains = EnergyShapingGains(
        kappa=(1.0 + a + 2.0 * rho + rho * rho * e + G) / n0**2,
        lam=(G - L) / n0**2,
        eps=eps,
        kd=kd_scaled * d0**2 / G,
        a=a,
        e=e,
        rho=rho,
    )
    if not gains.lam < 0:  # a stable pattern always gives lambda < 0 (its Hurwitz conditions)
        raise ValueError(f"the pattern gives lambda = {gains.lam:g} >= 0: no energy minimum")
    return gains


class EnergyShapingController:
    """The energy-shaping law as a controller: physical state in, the torque that realises the
    wheel acceleration v through ``plant``'s PFL out. SINGULAR where |D - n m_b| (the law's
    denominator, zero at theta_tilde) is below ``singular_guard``."""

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
            singular = np.abs(g.shaping_margin(theta)) < self.singular_guard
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
