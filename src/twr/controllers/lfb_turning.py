"""The LFB law of the reaction plant (:mod:`.lfb_reaction`) driving the turning plant
(:mod:`twr.plants.turning`, docs/turning.md section 8): pitch and forward speed act on
T = tau_L + tau_R, a yaw-rate loop acts on Delta = tau_R - tau_L.

In the normalised variables of the reaction law (q = s/l, tau = t sqrt(g/l), u = T/(M g r),
psi' = psidot sqrt(l/g)) eqs. T1-T2 are the reaction plant's eqs. 4 and 3r with one more
term each::

    e q'' + c theta'' - s theta'^2 = u + s psi'^2                              (T1)
    c q'' + (1+a) theta'' - s = -rho u + kappa s c psi'^2                       (T2)
    kappa = (M l^2 + Ixx - Izz) / (M l^2)

The input direction (1, -rho) is not that of the turn terms (s, kappa s c) unless kappa c =
-rho, so no T cancels them in both equations. The law cancels them where it can: its partial
feedback linearisation (:func:`pfl_input`) makes q'' = v exactly, and the pitch then reads

    theta'' = (s (1 + rho theta'^2) - n v) / D + E,     E = s (kappa c + rho) psi'^2 / D

E acts like more gravity. With the yaw rate psi' held, the construction of docs/reaction-
plant.md section 4 goes through with the potential of V0 raised by psi'^2 G(theta)/(1+a),
G = rho (1 - c) + kappa s^2/2, and E added to the drift (:func:`drift`)::

    V0 = 1/2 P theta'^2 + [(1 - c) + psi'^2 G] / (1+a)
    v  = -(kv Z + drift)/gamma,      dV1/dtau = -kv Z^2 + kd G/(1+a) d(psi'^2)/dtau

so at a constant yaw rate V1 = kd V0 + 1/2 kw W^2 is the certificate, and the yaw loop
(:func:`yaw_difference`: psidot -> psidot_ref exactly, at the rate ``yaw_gain``) bounds the
last term (docs/turning.md). At psi' = 0 every function is the reaction law's.
"""

from __future__ import annotations

import math

import numpy as np

from twr.controllers import lfb_reaction as planar
from twr.controllers.base import ControlStatus
from twr.controllers.lfb import DEFAULT_SINGULAR_GUARD, LFBGains
from twr.controllers.lfb_reaction import LFBReactionController
from twr.controllers.turning import TurningControlOutput, turning_output, wheel_torques
from twr.params import RobotParams, finite_real
from twr.plants import reaction
from twr.plants.turning import PSIDOT, THETA, THETADOT, V, yaw_inertia

__all__ = [
    "VARIANTS",
    "kappa",
    "turn_potential",
    "turn_pitch_acceleration",
    "V0",
    "drift",
    "V1",
    "law_v",
    "pfl_input",
    "omega1_level",
    "certificate_condition",
    "yaw_difference",
    "LFBTurningController",
]

_OK, _SINGULAR = int(ControlStatus.OK), int(ControlStatus.SINGULAR)

#: "turning": the turn terms handled as above (the default); "planar": T is the reaction
#: law's torque as if the robot did not turn (the turn terms ignored), for comparison.
VARIANTS = ("turning", "planar")


def kappa(params: RobotParams) -> float:
    """(M l^2 + Ixx - Izz) / (M l^2): the centrifugal pitch moment's factor in eq. T2, in
    units of the body's pitch inertia about the axle (dimensionless)."""
    params.require_turning("the turning LFB law")
    return (params.M * params.l**2 + params.Ixx - params.Izz) / (params.M * params.l**2)


def turn_potential(theta, params: RobotParams):
    """G(theta) = rho (1 - cos theta) + kappa sin^2 theta / 2: the potential a yaw rate
    psi' adds to V0, per psi'^2 and times 1/(1+a); dG/dtheta = s (kappa c + rho)."""
    s, c = np.sin(theta), np.cos(theta)
    return reaction.rho(params) * (1.0 - c) + 0.5 * kappa(params) * s * s


def turn_pitch_acceleration(theta, psip, params: RobotParams):
    """E = s (kappa c + rho) psi'^2 / (1 + a + rho c): the pitch acceleration (normalised) the
    yaw rate adds under the partial feedback linearisation q'' = v."""
    _, _, rh = planar.groups(params)
    s, c = np.sin(theta), np.cos(theta)
    return s * (kappa(params) * c + rh) * psip * psip / (1.0 + params.a + rh * c)


def V0(theta, thetap, psip, k1: float, params: RobotParams):
    """The pitch Lyapunov function at the yaw rate psi': the reaction law's V0 plus
    psi'^2 G(theta)/(1+a) (dimensionless)."""
    extra = psip * psip * turn_potential(theta, params) / (1.0 + params.a)
    return planar.V0(theta, thetap, k1, params) + extra


def drift(theta, thetap, psip, k1: float, params: RobotParams):
    """The part of dW/dtau free of v: the reaction law's drift plus mu E."""
    return planar.drift(theta, thetap, k1, params) + planar.mu(
        theta, k1, params
    ) * turn_pitch_acceleration(theta, psip, params)


def V1(qp, theta, thetap, psip, gains: LFBGains, params: RobotParams, qp_ref=0.0):
    """kd V0 + 1/2 kw W^2 at the yaw rate psi' (W is the reaction law's)."""
    w = planar.W(qp, theta, thetap, gains.k1, params, qp_ref)
    return gains.kd * V0(theta, thetap, psip, gains.k1, params) + 0.5 * gains.kw * w * w


def law_v(qp, theta, thetap, psip, gains: LFBGains, params: RobotParams, qp_ref=0.0):
    """The normalised wheel acceleration command v = -(kv Z + drift)/gamma (no guard)."""
    z = planar.Z(qp, theta, thetap, gains, params, qp_ref)
    d = drift(theta, thetap, psip, gains.k1, params)
    return -(gains.kv * z + d) / planar.gamma(theta, gains.k1, params)


def pfl_input(params: RobotParams, theta, thetap, psip, v):
    """The normalised input u that makes q'' = v on the turning plant::

        u = ([(1+a) e - c^2] v + s c - (1+a) s theta'^2 + s psi'^2 (kappa c^2 - (1+a))) / D

    the reaction plant's (:func:`twr.plants.reaction.pfl_input`) plus the turn terms."""
    s, c = np.sin(theta), np.cos(theta)
    a, _, rh = planar.groups(params)
    turn = s * psip * psip * (kappa(params) * c * c - (1.0 + a)) / (1.0 + a + rh * c)
    return reaction.pfl_input(params, theta, thetap, v) + turn


def omega1_level(
    gains: LFBGains,
    params: RobotParams,
    psip_min: float = 0.0,
    singular_guard: float = DEFAULT_SINGULAR_GUARD,
) -> float:
    """K(psi'_min) = kd [U(theta_c) + psi'_min^2 G(theta_c)] / (1+a), the level of the
    certified set whose yaw rate never falls below |psi'_min| (normalised); at 0 the reaction
    law's K (theta_c its certified tilt)."""
    tilt = planar.certified_tilt(gains.k1, params, singular_guard)
    extra = gains.kd * psip_min**2 * float(turn_potential(tilt, params)) / (1.0 + params.a)
    return planar.omega1_level(gains, params, singular_guard) + extra


def certificate_condition(
    k1: float, params: RobotParams, singular_guard: float = DEFAULT_SINGULAR_GUARD
) -> float:
    """min of kappa cos theta + rho over |theta| <= theta_c: the certificate at a yaw rate needs
    it >= 0 (then G grows with |theta| and the raised potential keeps the tilt inside theta_c);
    kappa cos theta + rho is monotone in cos theta, so the minimum sits at an end."""
    tilt = planar.certified_tilt(k1, params, singular_guard)
    k, rh = kappa(params), reaction.rho(params)
    return min(k * math.cos(tilt) + rh, k + rh)


def yaw_difference(params: RobotParams, state, yaw_rate_ref, yaw_gain: float):
    """Delta = tau_R - tau_L (N m) that makes psiddot = -yaw_gain (psidot - psidot_ref)
    exactly (eq. T3 solved for Delta)::

        Delta = (r/d) [J(theta) psiddot + 2 (M l^2 + Ixx - Izz) s c thetadot psidot
                       + M l s v psidot]
    """
    p = params
    state = np.asarray(state, dtype=float)
    v, th, thd, psid = state[..., V], state[..., THETA], state[..., THETADOT], state[..., PSIDOT]
    s, c = np.sin(th), np.cos(th)
    k = p.M * p.l**2 + p.Ixx - p.Izz
    wanted = -yaw_gain * (psid - yaw_rate_ref)
    coupling = 2.0 * k * s * c * thd * psid + p.M * p.l * s * v * psid
    return (p.r / p.d) * (yaw_inertia(p, th) * wanted + coupling)


class LFBTurningController:
    """The reaction plant's LFB law with the turn terms handled, and a yaw-rate loop, as a
    controller of the turning plant (:class:`twr.controllers.turning.TurningController`).

    Parameters
    ----------
    params : RobotParams
        The robot, with its turning parameters.
    gains : LFBGains
        The reaction law's gains (:func:`twr.controllers.lfb_reaction.design_lfb_reaction`).
    yaw_gain : float
        Rate of the yaw-rate loop, 1/s: psidot - psidot_ref decays as exp(-yaw_gain t).
    variant : {"turning", "planar"}
        :data:`VARIANTS`.
    singular_guard : float
        SINGULAR and both torques 0 where |P| is below it (the reaction law's guard).
    """

    def __init__(
        self,
        params: RobotParams,
        gains: LFBGains,
        yaw_gain: float,
        *,
        variant: str = "turning",
        singular_guard: float = DEFAULT_SINGULAR_GUARD,
    ) -> None:
        params.require_turning("the turning LFB law")
        if variant not in VARIANTS:
            raise ValueError(f"variant must be one of {VARIANTS}; got {variant!r}")
        self.planar = LFBReactionController(params, gains, singular_guard=singular_guard)
        self.params, self.gains, self.variant = params, gains, variant
        self.yaw_gain = finite_real(yaw_gain, "yaw_gain", "1/s", positive=True)
        self.singular_guard = self.planar.singular_guard
        self.name = "LFB (turning)" if variant == "turning" else "LFB (planar, turning)"

    @property
    def certified_tilt(self) -> float:
        """Tilt bound of the certified region, rad (the reaction law's)."""
        return self.planar.certified_tilt

    def describe(self) -> dict:
        """The reaction law's gains and tilts, the yaw gain (1/s), the variant and kappa."""
        return {
            **self.planar.describe(),
            "plant": "turning",
            "yaw_gain_per_s": self.yaw_gain,
            "variant": self.variant,
            "kappa": kappa(self.params),
        }

    def _normalised(self, state, speed_ref, yaw_rate_ref):
        p = self.params
        state = np.asarray(state, dtype=float)
        qp = state[..., V] / p.speed_scale
        thetap = state[..., THETADOT] * p.time_scale
        psip = state[..., PSIDOT] * p.time_scale
        qp_ref = np.asarray(speed_ref, dtype=float) / p.speed_scale
        psip_ref = np.asarray(yaw_rate_ref, dtype=float) * p.time_scale
        return state, qp, state[..., THETA], thetap, psip, qp_ref, psip_ref

    def total_torque(self, state, speed_ref=0.0):
        """T (N m) and the status of the pitch and speed law at the states (..., 6 or 8)."""
        p, g = self.params, self.gains
        state, qp, theta, thetap, psip, qp_ref, _ = self._normalised(state, speed_ref, 0.0)
        if self.variant == "planar":
            psip = np.zeros_like(psip)
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            singular = self.planar.singularity_margin(state) < 0.0
            v = law_v(qp, theta, thetap, psip, g, p, qp_ref)
            u = pfl_input(p, theta, thetap, psip, v)
        status = np.where(singular, _SINGULAR, _OK)
        return u * p.torque_scale, status

    def __call__(self, state, speed_ref=0.0, yaw_rate_ref=0.0) -> TurningControlOutput:
        total, status = self.total_torque(state, speed_ref)
        with np.errstate(invalid="ignore", over="ignore"):
            delta = yaw_difference(self.params, state, yaw_rate_ref, self.yaw_gain)
        return turning_output(state, *wheel_torques(total, delta), status)

    def singularity_margin(self, state):
        """|P| minus the guard (negative where the law reports SINGULAR)."""
        return self.planar.singularity_margin(state)

    def lyapunov(self, state, speed_ref=0.0, yaw_rate_ref=0.0):
        """V1 at the states' own yaw rate (dimensionless): the certificate of a constant yaw
        rate (the planar V1 for the ``planar`` variant)."""
        _, qp, theta, thetap, psip, qp_ref, _ = self._normalised(state, speed_ref, yaw_rate_ref)
        if self.variant == "planar":
            psip = np.zeros_like(psip)
        with np.errstate(invalid="ignore", over="ignore"):
            return V1(qp, theta, thetap, psip, self.gains, self.params, qp_ref)

    def planar_lyapunov(self, state, speed_ref=0.0):
        """The reaction law's V1 of (v, theta, thetadot), whatever the yaw rate."""
        return self.planar.lyapunov(np.asarray(state, dtype=float)[..., :4], speed_ref)

    def omega1_level(self, yaw_rate_min: float = 0.0) -> float:
        """The level K of the certified set whose yaw rate stays at or above |yaw_rate_min|
        (rad/s) for these gains and this guard (:func:`omega1_level`)."""
        rate = finite_real(yaw_rate_min, "yaw_rate_min", "rad/s") * self.params.time_scale
        return omega1_level(self.gains, self.params, rate, self.singular_guard)

    def in_region(self, state, speed_ref: float = 0.0, yaw_rate_ref: float = 0.0):
        """True where a start is certified for constant references: |theta| below the certified
        tilt and V1 (at its own yaw rate) below K at the smallest |psidot| of the yaw loop's
        transient (0 when it changes sign; docs/turning.md, section 8). The ``planar`` variant
        certifies the reaction law's region at zero yaw rate only.

        Raises
        ------
        ValueError
            For a robot whose kappa cos theta + rho turns negative inside the certified tilt
            (a body much wider in yaw than in roll), which the certificate does not cover.
        """
        state = np.asarray(state, dtype=float)
        speed_ref = finite_real(speed_ref, "speed_ref", "m/s")
        yaw_rate_ref = finite_real(yaw_rate_ref, "yaw_rate_ref", "rad/s")
        if self.variant == "planar":
            still = (state[..., PSIDOT] == 0.0) & (yaw_rate_ref == 0.0)
            return still & self.planar.in_region(state[..., :4], speed_ref)
        margin = certificate_condition(self.gains.k1, self.params, self.singular_guard)
        if margin < 0.0:
            raise ValueError(
                f"the turning certificate needs kappa cos(theta) + rho >= 0 inside the certified "
                f"tilt; this robot has {margin:.4g} (Izz too large against M l^2 + Ixx)"
            )
        rate0 = state[..., PSIDOT]
        same_sign = rate0 * yaw_rate_ref > 0.0
        slowest = np.where(same_sign, np.minimum(np.abs(rate0), abs(yaw_rate_ref)), 0.0)
        level = np.vectorize(self.omega1_level)(slowest)
        inside = np.abs(state[..., THETA]) < self.certified_tilt
        with np.errstate(invalid="ignore"):
            return inside & (self.lyapunov(state, speed_ref, yaw_rate_ref) < level)
