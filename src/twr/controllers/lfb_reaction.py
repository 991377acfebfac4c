"""The LFB law re-derived for the reaction plant (:mod:`twr.plants.reaction`), in the
normalised variables of docs/reaction-plant.md (sections 3-6).

With e = 1 + delta + b, rho = r/l, c = cos th, s = sin th, n = c + rho e, D = 1 + a + rho c::

    P     = k1 n^2 - (1 + a + 2 rho c + rho^2 e)/(1+a)        kinetic coefficient of V0
    V0    = 1/2 P th'^2 + (1 - c)/(1+a)
    mu    = k1 n - rho/(1+a)
    W     = (q' - q'_ref)/(1+a) + mu th'
    gamma = -P / D,   drift = -k1 s th'^2 + mu s (1 + rho th'^2)/D,   dW/dtau = gamma v + drift
    V1    = kd V0 + 1/2 kw W^2,   Z = kd n th' + kw W
    v     = -(kv Z + drift)/gamma,   dV1/dtau = -kv Z^2

At rho = 0 every expression is the paper's (corrected) one: n = c, P = k1 c^2 - 1, mu = k1 c,
drift = k1 beta. The law is singular where P = 0, at |theta| = theta_tilde (the root of a
quadratic in cos theta); for the paper's robot theta_tilde passes 90 degrees once k1 > 1.21.
The certified tilt is where P equals the law's singularity guard (a little inside
theta_tilde: the guarded law gives no torque beyond it), capped at 90 degrees, where the body
is on the floor.

The design rule (docs/reaction-plant.md, section 5): V0 is positive definite when P(0) > 0,
that is k1 > k1_min = (1 + a + 2 rho + rho^2 e)/((1+a)(1 + rho e)^2), which is below 1 for
every rho > 0 (the paper's k1 > 1 is the case rho = 0). On (k1_min, inf) theta_tilde grows
strictly from 0, so every requested tilt has one k1: the smallest whose singularity lies
outside the region, k1 = kappa(theta_tilde) of :func:`k1_for_theta_tilde`.
"""

from __future__ import annotations

import math
from dataclasses import asdict

import numpy as np

from twr.controllers.base import ControlOutput, ControlStatus, nonfinite_guard
from twr.controllers.lfb import (
    DEFAULT_SINGULAR_GUARD,
    MAX_K1,
    MAX_SINGULAR_GUARD,
    LFBController,
    LFBGains,
    check_law_arguments,
)
from twr.params import RobotParams, finite_real
from twr.plants import reaction
from twr.plants.model import THETA

__all__ = [
    "FALL_ANGLE",
    "groups",
    "kinetic_coefficient",
    "V0",
    "mu",
    "W",
    "gamma",
    "drift",
    "V1",
    "Z",
    "law_v",
    "k1_lower_bound",
    "theta_tilde",
    "certified_tilt",
    "k1_for_theta_tilde",
    "omega0_level",
    "omega1_level",
    "characteristic_polynomial",
    "slowest_rate_bound",
    "design_lfb_reaction",
    "LFBReactionController",
]

#: Tilt (rad) at which the body reaches the floor; the certificate never extends past it.
FALL_ANGLE = math.pi / 2


def groups(params: RobotParams) -> tuple[float, float, float]:
    """(a, e, rho) = (Ip/(M l^2), 1 + delta + b, r/l), the groups the law depends on."""
    return params.a, 1.0 + params.delta + params.b, reaction.rho(params)


def kinetic_coefficient(theta, k1: float, params: RobotParams):
    """P = k1 (c + rho e)^2 - (1 + a + 2 rho c + rho^2 e)/(1+a), the factor of th'^2/2 in V0."""
    check_law_arguments({"theta": theta}, k1=k1)
    return _kinetic_coefficient(theta, k1, params)


def V0(theta, thetap, k1: float, params: RobotParams):
    """Pitch Lyapunov function 1/2 P th'^2 + (1 - cos th)/(1+a) (dimensionless)."""
    check_law_arguments({"theta": theta, "thetap": thetap}, k1=k1)
    return _V0(theta, thetap, k1, params)


def mu(theta, k1: float, params: RobotParams):
    """Coefficient of th' in W: k1 (c + rho e) - rho/(1+a)."""
    check_law_arguments({"theta": theta}, k1=k1)
    return _mu(theta, k1, params)


def W(qp, theta, thetap, k1: float, params: RobotParams, qp_ref: float = 0.0):
    """Auxiliary variable (q' - q'_ref)/(1+a) + mu th'."""
    check_law_arguments({"qp": qp, "theta": theta, "thetap": thetap}, k1=k1, qp_ref=qp_ref)
    return _W(qp, theta, thetap, k1, params, qp_ref)


def gamma(theta, k1: float, params: RobotParams):
    """Coefficient of v in dW/dtau: -P/(1 + a + rho c); negative inside the certified tilt."""
    check_law_arguments({"theta": theta}, k1=k1)
    return _gamma(theta, k1, params)


def drift(theta, thetap, k1: float, params: RobotParams):
    """Part of dW/dtau free of v: -k1 s th'^2 + mu s (1 + rho th'^2)/(1 + a + rho c)."""
    check_law_arguments({"theta": theta, "thetap": thetap}, k1=k1)
    return _drift(theta, thetap, k1, params)


def V1(qp, theta, thetap, gains: LFBGains, params: RobotParams, qp_ref: float = 0.0):
    """Full Lyapunov function kd V0 + 1/2 kw W^2."""
    check_law_arguments({"qp": qp, "theta": theta, "thetap": thetap}, qp_ref=qp_ref)
    return _V1(qp, theta, thetap, gains, params, qp_ref)


def Z(qp, theta, thetap, gains: LFBGains, params: RobotParams, qp_ref: float = 0.0):
    """Z = kd (c + rho e) th' + kw W, so that dV1/dtau = Z (gamma v + drift)."""
    check_law_arguments({"qp": qp, "theta": theta, "thetap": thetap}, qp_ref=qp_ref)
    return _Z(qp, theta, thetap, gains, params, qp_ref)


def law_v(qp, theta, thetap, gains: LFBGains, params: RobotParams, qp_ref: float = 0.0):
    """Normalised wheel acceleration command v = -(kv Z + drift)/gamma (no guard)."""
    check_law_arguments({"qp": qp, "theta": theta, "thetap": thetap}, qp_ref=qp_ref)
    return _law_v(qp, theta, thetap, gains, params, qp_ref)


def _kinetic_coefficient(theta, k1: float, params: RobotParams):
    a, e, rh = groups(params)
    c = np.cos(theta)
    return k1 * (c + rh * e) ** 2 - (1.0 + a + 2.0 * rh * c + rh * rh * e) / (1.0 + a)


def _V0(theta, thetap, k1: float, params: RobotParams):
    return 0.5 * _kinetic_coefficient(theta, k1, params) * thetap * thetap + (
        1.0 - np.cos(theta)
    ) / (1.0 + params.a)


def _mu(theta, k1: float, params: RobotParams):
    a, e, rh = groups(params)
    return k1 * (np.cos(theta) + rh * e) - rh / (1.0 + a)


def _W(qp, theta, thetap, k1: float, params: RobotParams, qp_ref: float = 0.0):
    return (qp - qp_ref) / (1.0 + params.a) + _mu(theta, k1, params) * thetap


def _gamma(theta, k1: float, params: RobotParams):
    a, _, rh = groups(params)
    return -_kinetic_coefficient(theta, k1, params) / (1.0 + a + rh * np.cos(theta))


def _drift(theta, thetap, k1: float, params: RobotParams):
    a, _, rh = groups(params)
    s, c = np.sin(theta), np.cos(theta)
    tp2 = thetap * thetap
    return -k1 * s * tp2 + _mu(theta, k1, params) * s * (1.0 + rh * tp2) / (1.0 + a + rh * c)


def _V1(qp, theta, thetap, gains: LFBGains, params: RobotParams, qp_ref: float = 0.0):
    w = _W(qp, theta, thetap, gains.k1, params, qp_ref)
    return gains.kd * _V0(theta, thetap, gains.k1, params) + 0.5 * gains.kw * w * w


def _Z(qp, theta, thetap, gains: LFBGains, params: RobotParams, qp_ref: float = 0.0):
    _, e, rh = groups(params)
    w = _W(qp, theta, thetap, gains.k1, params, qp_ref)
    return gains.kd * (np.cos(theta) + rh * e) * thetap + gains.kw * w


def _law_v(qp, theta, thetap, gains: LFBGains, params: RobotParams, qp_ref: float = 0.0):
    z = _Z(qp, theta, thetap, gains, params, qp_ref)
    return -(gains.kv * z + _drift(theta, thetap, gains.k1, params)) / _gamma(
        theta, gains.k1, params
    )


def k1_lower_bound(params: RobotParams) -> float:
    """k1_min = (1 + a + 2 rho + rho^2 e)/((1+a)(1 + rho e)^2): P(0) = 0 there, so V0 is
    positive definite (and the law defined at the upright) for k1 > k1_min only. Below 1 for
    every rho > 0: (1+a)(1 + rho e)^2 - (1 + a + 2 rho + rho^2 e) = rho ((1+a) e - 1)(2 + rho e)."""
    a, e, rh = groups(params)
    return (1.0 + a + 2.0 * rh + rh * rh * e) / ((1.0 + a) * (1.0 + rh * e) ** 2)


def _tilt_where_p_is(level: float, k1: float, params: RobotParams) -> float:
    """Smallest |theta| (rad) where P = ``level`` (>= 0); pi if P > level everywhere, 0 if
    P(0) <= level.

    (1+a) (P - level) is the quadratic A c^2 + B c + C in c = cos theta with A = k1 (1+a),
    B = 2 rho (k1 (1+a) e - 1), C = k1 (1+a) rho^2 e^2 - (1+a) - rho^2 e - (1+a) level,
    opening upwards; with P > level at c = 1 the tilt is arccos of its larger root when that
    root lies in (-1, 1).
    """
    a, e, rh = groups(params)
    qa = k1 * (1.0 + a)
    qb = 2.0 * rh * (k1 * (1.0 + a) * e - 1.0)
    qc = k1 * (1.0 + a) * rh * rh * e * e - (1.0 + a) - rh * rh * e - (1.0 + a) * level
    if qa + qb + qc <= 0.0:
        return 0.0
    disc = qb * qb - 4.0 * qa * qc
    if disc < 0.0:
        return math.pi
    root = (-qb + math.sqrt(disc)) / (2.0 * qa)
    return math.pi if not -1.0 < root < 1.0 else math.acos(root)


def theta_tilde(k1: float, params: RobotParams) -> float:
    """Smallest |theta| (rad) where P = 0 and the law is singular; pi if P > 0 everywhere,
    0 if P(0) <= 0 (k1 at or below :func:`k1_lower_bound`)."""
    return _tilt_where_p_is(0.0, finite_real(k1, "k1", positive=True, high=MAX_K1), params)


def certified_tilt(
    k1: float, params: RobotParams, singular_guard: float = DEFAULT_SINGULAR_GUARD
) -> float:
    """The tilt bound of the certified region, rad: the smallest |theta| where P equals the
    guard (beyond it the guarded law returns SINGULAR and no torque), capped at FALL_ANGLE.
    At small theta_tilde the band between this and the singularity is most of the region."""
    k1 = finite_real(k1, "k1", positive=True, high=MAX_K1)
    singular_guard = _singular_guard(singular_guard, k1, params)
    return min(_tilt_where_p_is(singular_guard, k1, params), FALL_ANGLE)


def _singular_guard(singular_guard, k1: float, params: RobotParams) -> float:
    """The law's guard as a float in (0, P(0)): from P(0) up, the law is singular upright."""
    guard = finite_real(singular_guard, "singular_guard", positive=True)
    p_upright = float(_kinetic_coefficient(0.0, k1, params))
    if not guard < p_upright:
        raise ValueError(
            f"singular_guard must be in (0, {p_upright:g}) (below P(0)); got {singular_guard}"
        )
    return guard


def _k1_floor(params: RobotParams, singular_guard: float) -> float:
    """The k1 at which P(0) = (k1 - k1_min)(1 + rho e)^2 equals the singularity guard."""
    _, e, rh = groups(params)
    return k1_lower_bound(params) + singular_guard / (1.0 + rh * e) ** 2


def tilt_range(params: RobotParams, singular_guard: float = DEFAULT_SINGULAR_GUARD):
    """(low, high), rad: the singularities a design may ask for. Below ``low`` the law's P(0)
    is within the singularity guard; at ``high`` (pi, or arccos(-rho e) when rho e < 1) the
    factor n = c + rho e of the construction vanishes."""
    _, e, rh = groups(params)
    high = math.pi if rh * e >= 1.0 else math.acos(-rh * e)
    return theta_tilde(_k1_floor(params, singular_guard), params), high


def k1_for_theta_tilde(
    theta_tilde_rad: float, params: RobotParams, singular_guard: float = DEFAULT_SINGULAR_GUARD
) -> float:
    """The k1 whose singularity sits at ``theta_tilde_rad``: P = 0 there, solved for k1,

        kappa(theta) = (1 + a + 2 rho c + rho^2 e)/((1+a)(c + rho e)^2),

    which grows strictly with |theta| while n = c + rho e > 0 (d kappa/d theta = 2 s D/((1+a)
    n^3)), from k1_min at the upright: every tilt of :func:`tilt_range` has exactly one k1, the
    smallest that keeps the singularity outside |theta| < theta_tilde. The error names the
    range in degrees.
    """
    a, e, rh = groups(params)
    singular_guard = finite_real(
        singular_guard, "singular_guard", positive=True, high=MAX_SINGULAR_GUARD
    )
    theta_tilde_rad = finite_real(theta_tilde_rad, "theta_tilde_rad", "rad")
    low, high = tilt_range(params, singular_guard)
    if not low < theta_tilde_rad < high:
        raise ValueError(
            f"theta_tilde of the reaction plant must be in ({math.degrees(low):.4g}, "
            f"{math.degrees(high):.4g}) degrees for this robot (closer to 0 the law is singular "
            f"near upright); got {math.degrees(theta_tilde_rad):g}"
        )
    c = math.cos(theta_tilde_rad)
    return (1.0 + a + 2.0 * rh * c + rh * rh * e) / ((1.0 + a) * (c + rh * e) ** 2)


def omega0_level(
    k1: float, params: RobotParams, singular_guard: float = DEFAULT_SINGULAR_GUARD
) -> float:
    """Level of Omega_0: V0 < (1 - cos theta_c)/(1+a), theta_c = :func:`certified_tilt`."""
    return (1.0 - math.cos(certified_tilt(k1, params, singular_guard))) / (1.0 + params.a)


def omega1_level(
    gains: LFBGains, params: RobotParams, singular_guard: float = DEFAULT_SINGULAR_GUARD
) -> float:
    """Level K of Omega_1: V1 < kd times the Omega_0 level."""
    return gains.kd * omega0_level(gains.k1, params, singular_guard)


def characteristic_polynomial(params: RobotParams, gains: LFBGains) -> np.ndarray:
    """Linearised closed loop of (q', theta, theta') in normalised time, highest power first,
    scaled by p0 = (1+a) P(0) (docs/reaction-plant.md, section 6)::

        p0 s^3 + kv (kw p0 + kd (1+a) (1 + rho e)^2) s^2 + s + kv kw
    """
    a, e, rh = groups(params)
    p0 = (1.0 + a) * float(_kinetic_coefficient(0.0, gains.k1, params))
    n0 = 1.0 + rh * e
    return np.array(
        [p0, gains.kv * (gains.kw * p0 + gains.kd * (1.0 + a) * n0 * n0), 1.0, gains.kv * gains.kw]
    )


def slowest_rate_bound(params: RobotParams, k1: float) -> float:
    """Largest decay rate (1/s) that any gains give the slowest linear mode: 1/sqrt(3 p0) in
    normalised time, times sqrt(g/l)."""
    k1 = finite_real(k1, "k1", high=MAX_K1)
    p0 = (1.0 + params.a) * float(_kinetic_coefficient(0.0, k1, params))
    if not p0 > 0.0:
        raise ValueError(
            f"k1 must be greater than {k1_lower_bound(params):.6g} (P(0) > 0) for this robot; "
            f"got {k1!r}"
        )
    return 1.0 / math.sqrt(3.0 * p0) / params.time_scale


def design_lfb_reaction(
    params: RobotParams,
    theta_tilde_rad: float | None = None,
    *,
    k1: float | None = None,
    kv: float = 1.0,
) -> LFBGains:
    """Gains with the singularity at ``theta_tilde_rad`` (or the given ``k1``) and the
    linearised loop at the triple pole -sigma, sigma = 1/sqrt(3 p0) (normalised time):
    kv kw = sigma/3 and kv kd = 8 sigma p0 / (3 (1+a) (1 + rho e)^2)."""
    if (theta_tilde_rad is None) == (k1 is None):
        raise ValueError("give exactly one of theta_tilde (rad) and k1")
    kv = finite_real(kv, "kv", positive=True)
    a, e, rh = groups(params)
    if k1 is None:
        k1 = k1_for_theta_tilde(finite_real(theta_tilde_rad, "theta_tilde_rad", "rad"), params)
    else:
        k_low = _k1_floor(params, DEFAULT_SINGULAR_GUARD)
        if not (math.isfinite(k1) and k1 > k_low):
            raise ValueError(
                f"k1 of the reaction plant's law must be greater than {k_low:.6g} for this "
                f"robot (P(0) above the singularity guard); got {k1!r}"
            )
    p0 = (1.0 + a) * float(_kinetic_coefficient(0.0, k1, params))
    sigma = 1.0 / math.sqrt(3.0 * p0)
    kd = 8.0 * sigma * p0 / (3.0 * (1.0 + a) * (1.0 + rh * e) ** 2 * kv)
    kw = sigma / (3.0 * kv)
    if not all(math.isfinite(g) and g > 0 for g in (kd, kw)):  # kv near 0 or near overflow
        raise ValueError(
            f"kv must be a finite number > 0 that keeps kd and kw finite and > 0; kv = {kv:g} "
            f"makes kd = {kd:g} and kw = {kw:g}: give a kv of order 1"
        )
    return LFBGains(k1=k1, kd=kd, kv=kv, kw=kw)


class LFBReactionController:
    """The re-derived LFB law as a controller for the reaction plant: physical state and speed
    reference (m/s) in, total motor torque (N m) out, with the interface of
    :class:`twr.controllers.lfb.LFBController`.

    Parameters
    ----------
    params : RobotParams
    gains : LFBGains
    singular_guard : float
        SINGULAR and torque 0 where |P| (the kinetic coefficient of V0) is below it.
    """

    def __init__(
        self,
        params: RobotParams,
        gains: LFBGains,
        *,
        singular_guard: float = DEFAULT_SINGULAR_GUARD,
    ) -> None:
        singular_guard = _singular_guard(singular_guard, gains.k1, params)
        self.params = params
        self.gains = gains
        self.singular_guard = float(singular_guard)
        self.name = "LFB (reaction)"

    @property
    def theta_tilde(self) -> float:
        """The design's tilt min(singularity, 90 deg), rad."""
        return min(theta_tilde(self.gains.k1, self.params), FALL_ANGLE)

    @property
    def certified_tilt(self) -> float:
        """Tilt bound of the certified region, rad: where |P| reaches the guard (at most 90)."""
        return certified_tilt(self.gains.k1, self.params, self.singular_guard)

    def describe(self) -> dict:
        """The gains, the design's tilt and the certified tilt (deg) and the plant."""
        return {
            **asdict(self.gains),
            "theta_tilde_deg": math.degrees(self.theta_tilde),
            "certified_tilt_deg": math.degrees(self.certified_tilt),
            "plant": "reaction",
        }

    #: (state, q', theta, theta', q'_ref) of physical states: the same scaling as the paper's.
    _normalised = LFBController._normalised

    def __call__(self, state, speed_ref: float = 0.0) -> ControlOutput:
        p, g = self.params, self.gains
        state, qp, theta, thetap, qp_ref = self._normalised(state, speed_ref)
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            singular = np.abs(_kinetic_coefficient(theta, g.k1, p)) < self.singular_guard
            v = _law_v(qp, theta, thetap, g, p, qp_ref)
            u = reaction.pfl_input(p, theta, thetap, v)
        torque = np.where(singular, 0.0, u * p.torque_scale)
        status = np.where(singular, ControlStatus.SINGULAR, ControlStatus.OK)
        torque, status = nonfinite_guard(state, torque, status)
        return ControlOutput(torque=torque, status=status.astype(np.int8))

    def singularity_margin(self, state):
        """|P| minus the guard (negative where the law reports SINGULAR)."""
        theta = np.asarray(state, dtype=float)[..., THETA]
        return np.abs(_kinetic_coefficient(theta, self.gains.k1, self.params)) - self.singular_guard

    def lyapunov(self, state, speed_ref: float = 0.0):
        """V1 at the physical states (dimensionless)."""
        _, qp, theta, thetap, qp_ref = self._normalised(state, speed_ref)
        with np.errstate(invalid="ignore", over="ignore"):
            return _V1(qp, theta, thetap, self.gains, self.params, qp_ref)

    def omega0_level(self) -> float:
        """Level of Omega_0 for this k1 and this guard."""
        return omega0_level(self.gains.k1, self.params, self.singular_guard)

    def omega1_level(self) -> float:
        """K of Omega_1 for these gains and this guard."""
        return omega1_level(self.gains, self.params, self.singular_guard)

    def in_region(self, state, speed_ref: float = 0.0):
        """True where the state lies in Omega_1: |theta| < certified tilt and V1 < K."""
        state = np.asarray(state, dtype=float)
        speed_ref = finite_real(speed_ref, "speed_ref", "m/s")
        inside = np.abs(state[..., THETA]) < self.certified_tilt
        with np.errstate(invalid="ignore"):
            return inside & (self.lyapunov(state, speed_ref) < self.omega1_level())
