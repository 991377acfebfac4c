"""The Lyapunov-function-based (LFB) law of the paper (eqs. 10-18), in the corrected reading of
docs/errata.md, with the printed form kept as a named variant.

Every function of the law is pure and works in normalised variables (theta in rad, theta' =
dtheta/dtau, q' = dq/dtau, tau = t sqrt(g/l)); :class:`LFBController` converts the physical
state, calls them and returns the wheel torque in N m.

Corrected law (default, ``variant="corrected"``)::

    V0 = 1/2 (k1 cos^2 th - 1) th'^2 + (1 - cos th)/(1+a)                       (eq. 10)
    beta = sin th (cos th/(1+a) - th'^2),   gamma = (1 - k1 cos^2 th)/(1+a)      (eq. 11)
    W  = (q' - q'_ref)/(1+a) + k1 th' cos th                                    (eq. 13, corrected)
    V1 = kd V0 + 1/2 kw W^2                                                     (eq. 12)
    Z  = kd th' cos th + kw W                                                   (the paper's W')
    v  = -(kv Z + k1 beta)/gamma                                                (eq. 16)
    dV1/dtau = -kv Z^2

Printed law (``variant="printed"``): W = (q' - q'_ref + k1 th' cos th)/(1+a), V1 = kd V0 +
1/2 W^2 and Z = kd th' cos th + W/(1+a), as eqs. 13-16 are printed (kw and kv not used). It
does not make dV1/dtau = -Z^2: a residual a v W/(1+a)^2 remains.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from twr.controllers.base import ControlOutput, ControlStatus, nonfinite_guard
from twr.params import RobotParams, finite_real, real_array, real_values
from twr.plants.model import THETA, THETADOT, XDOT, pfl_input, to_normalised_speed

__all__ = [
    "LFBGains",
    "LFBController",
    "VARIANTS",
    "V0",
    "beta",
    "gamma",
    "W",
    "Z",
    "V1",
    "law_v",
    "theta_tilde",
    "certified_tilt",
    "k1_for_theta_tilde",
    "omega0_level",
    "omega1_level",
    "DEFAULT_SINGULAR_GUARD",
]

VARIANTS = ("corrected", "printed")

#: The law reports SINGULAR where |1 - k1 cos^2 theta| (that is |gamma| (1+a)) falls below
#: this: gamma -> 0 at |theta| = theta_tilde and v = -(kv Z + k1 beta)/gamma overflows there.
DEFAULT_SINGULAR_GUARD = 1e-3
#: Largest guard a law takes: |1 - k1 cos^2| and |P| are of order 1 near upright, so a guard
#: of 1 or more would stop the law everywhere.
MAX_SINGULAR_GUARD = 1.0


#: Largest k1 the pure functions of the laws take: theta_tilde = arccos(1/sqrt(k1)) is within
#: 1e-6 rad of 90 degrees there, and beyond it k1 (c + rho e)^2 of the reaction law overflows.
MAX_K1 = 1e12


@dataclass(frozen=True)
class LFBGains:
    """Gains of the LFB law (dimensionless).

    Parameters
    ----------
    k1 : float
        Shape of V0, > 0; each law bounds it further: the paper's law needs k1 > 1 (V0
        positive definite, the certified tilt theta_tilde = arccos(1/sqrt(k1))), the reaction
        plant's law P(0) > 0 (:func:`twr.controllers.lfb_reaction.k1_lower_bound`, below 1).
    kd : float
        Weight of V0 in V1, > 0.
    kv : float
        Damping gain of the law, > 0 (the paper has 1).
    kw : float
        Weight of W^2 in V1, > 0 (the paper's scaling: 1/(1+a)^2).
    """

    k1: float
    kd: float
    kv: float = 1.0
    kw: float = 1.0

    def __post_init__(self) -> None:
        checks = {
            "k1": (0.0, "> 0"),
            "kd": (0.0, "> 0"),
            "kv": (0.0, "> 0"),
            "kw": (0.0, "> 0"),
        }
        for name, (low, rule) in checks.items():
            value = getattr(self, name)
            real = isinstance(value, int | float | np.integer | np.floating)
            number = float(value) if real and not isinstance(value, bool) else math.nan
            if not (math.isfinite(number) and number > low):
                raise ValueError(f"LFB gain {name} must be a finite number {rule}; got {value!r}")
            object.__setattr__(self, name, number)

    @classmethod
    def paper_scaling(cls, params: RobotParams, k1: float, kd: float) -> LFBGains:
        """The closest consistent reading of the paper: kv = 1, kw = 1/(1+a)^2, so that
        V1 = kd V0 + 1/2 (W/(1+a))^2."""
        return cls(k1=k1, kd=kd, kv=1.0, kw=1.0 / (1.0 + params.a) ** 2)

    @property
    def theta_tilde(self) -> float:
        """Certified tilt bound arccos(1/sqrt(k1)) of the paper's law, rad (k1 > 1)."""
        if not self.k1 > 1.0:
            raise ValueError(f"the paper's law needs k1 > 1 for a certified tilt; k1 = {self.k1}")
        return theta_tilde(self.k1)


def theta_tilde(k1: float) -> float:
    """theta_tilde = arccos(1/sqrt(k1)) (rad): gamma vanishes at |theta| = theta_tilde."""
    return math.acos(1.0 / math.sqrt(finite_real(k1, "k1", low=1.0)))


def _singular_guard(singular_guard) -> float:
    """The law's guard as a float in (0, :data:`MAX_SINGULAR_GUARD`)."""
    guard = finite_real(singular_guard, "singular_guard", positive=True)
    if guard >= MAX_SINGULAR_GUARD:
        raise ValueError(f"singular_guard must be in (0, {MAX_SINGULAR_GUARD:g}); got {guard!r}")
    return guard


def certified_tilt(k1: float, singular_guard: float = DEFAULT_SINGULAR_GUARD) -> float:
    """The tilt (rad) where the law stops acting: |1 - k1 cos^2 theta| reaches the guard at
    arccos(sqrt((1 + guard)/k1)), a little inside theta_tilde. The certified set ends there, so
    that every certified state is one the guarded law acts on. k1 must exceed 1 + the guard."""
    singular_guard = _singular_guard(singular_guard)
    k1 = finite_real(k1, "k1")
    if not k1 > 1.0 + singular_guard:
        raise ValueError(
            f"k1 must be greater than {1.0 + singular_guard:.15g} (1 + the law's singularity "
            f"guard) for a certified tilt; got {k1!r}"
        )
    return math.acos(math.sqrt((1.0 + singular_guard) / k1))


def k1_for_theta_tilde(theta_tilde_rad: float) -> float:
    """The k1 whose theta_tilde is the given angle (rad): 1/cos^2. The angle must leave
    k1 above 1 + :data:`DEFAULT_SINGULAR_GUARD` (about 1.81 degrees), where the law is defined
    near upright."""
    low = math.acos(1.0 / math.sqrt(1.0 + DEFAULT_SINGULAR_GUARD))
    real = isinstance(theta_tilde_rad, int | float | np.integer | np.floating)
    if not real or isinstance(theta_tilde_rad, bool):
        raise ValueError(f"theta_tilde must be a number (rad); got {theta_tilde_rad!r}")
    if not low < theta_tilde_rad < math.pi / 2:
        raise ValueError(
            f"theta_tilde must be in ({math.degrees(low):.3g}, 90) degrees (closer to 0 the "
            f"law is singular near upright); got {math.degrees(theta_tilde_rad):.6g}"
        )
    return 1.0 / math.cos(theta_tilde_rad) ** 2


def check_law_arguments(states: dict, **constants) -> None:
    """The checks of the pure functions' arguments at the public boundary: the state values
    and the reference qp_ref are real numbers (any shape; NaN goes through, as in numpy), k1
    and a finite and > 0."""
    for name, value in states.items():
        real_values(value, name)
    for name, value in constants.items():
        if name == "qp_ref":  # a number or one per state
            real_values(value, name)
        else:
            finite_real(value, name, positive=True, high=MAX_K1 if name == "k1" else None)


def V0(theta, thetap, k1: float, a: float):
    """Pitch Lyapunov function, eq. 10 (dimensionless)."""
    check_law_arguments({"theta": theta, "thetap": thetap}, k1=k1, a=a)
    return _v0(theta, thetap, k1, a)


def _v0(theta, thetap, k1, a):
    c = np.cos(theta)
    return 0.5 * (k1 * c * c - 1.0) * thetap * thetap + (1.0 - c) / (1.0 + a)


def beta(theta, thetap, a: float):
    """beta = sin(theta) (cos(theta)/(1+a) - theta'^2), eq. 11."""
    check_law_arguments({"theta": theta, "thetap": thetap}, a=a)
    return _beta(theta, thetap, a)


def _beta(theta, thetap, a):
    return np.sin(theta) * (np.cos(theta) / (1.0 + a) - thetap * thetap)


def gamma(theta, k1: float, a: float):
    """gamma = (1 - k1 cos^2 theta)/(1+a), eq. 11; negative inside |theta| < theta_tilde."""
    check_law_arguments({"theta": theta}, k1=k1, a=a)
    return _gamma(theta, k1, a)


def _gamma(theta, k1, a):
    c = np.cos(theta)
    return (1.0 - k1 * c * c) / (1.0 + a)


def W(qp, theta, thetap, k1: float, a: float, qp_ref: float = 0.0, variant: str = "corrected"):
    """Auxiliary variable of eq. 13, corrected (default) or as printed."""
    check_law_arguments({"qp": qp, "theta": theta, "thetap": thetap}, k1=k1, a=a, qp_ref=qp_ref)
    return _w(qp, theta, thetap, k1, a, qp_ref, variant)


def _w(qp, theta, thetap, k1, a, qp_ref, variant):
    if variant == "corrected":
        return (qp - qp_ref) / (1.0 + a) + k1 * thetap * np.cos(theta)
    if variant == "printed":
        return (qp - qp_ref + k1 * thetap * np.cos(theta)) / (1.0 + a)
    raise ValueError(f"variant must be one of {VARIANTS}; got {variant!r}")


def V1(qp, theta, thetap, gains: LFBGains, a: float, qp_ref: float = 0.0, variant="corrected"):
    """Full Lyapunov function, eq. 12: kd V0 + 1/2 kw W^2 (printed: kd V0 + 1/2 W^2)."""
    check_law_arguments({"qp": qp, "theta": theta, "thetap": thetap}, a=a, qp_ref=qp_ref)
    return _v1(qp, theta, thetap, gains, a, qp_ref, variant)


def _v1(qp, theta, thetap, gains, a, qp_ref, variant):
    w = _w(qp, theta, thetap, gains.k1, a, qp_ref, variant)
    kw = gains.kw if variant == "corrected" else 1.0
    return gains.kd * _v0(theta, thetap, gains.k1, a) + 0.5 * kw * w * w


def Z(qp, theta, thetap, gains: LFBGains, a: float, qp_ref: float = 0.0, variant="corrected"):
    """Z = kd theta' cos(theta) + kw W, the factor with dV1/dtau = Z (k1 beta + v gamma);
    the paper's "W'" of eqs. 15-16. Printed variant: kd theta' cos(theta) + W/(1+a)."""
    check_law_arguments({"qp": qp, "theta": theta, "thetap": thetap}, a=a, qp_ref=qp_ref)
    return _z(qp, theta, thetap, gains, a, qp_ref, variant)


def _z(qp, theta, thetap, gains, a, qp_ref, variant):
    w = _w(qp, theta, thetap, gains.k1, a, qp_ref, variant)
    kw = gains.kw if variant == "corrected" else 1.0 / (1.0 + a)
    return gains.kd * thetap * np.cos(theta) + kw * w


def law_v(qp, theta, thetap, gains: LFBGains, a: float, qp_ref: float = 0.0, variant="corrected"):
    """Normalised acceleration command v = -(kv Z + k1 beta)/gamma, eq. 16 (no guard: the
    caller checks gamma; see :class:`LFBController`). The printed variant uses kv = 1."""
    check_law_arguments({"qp": qp, "theta": theta, "thetap": thetap}, a=a, qp_ref=qp_ref)
    return _law_v(qp, theta, thetap, gains, a, qp_ref, variant)


def _law_v(qp, theta, thetap, gains, a, qp_ref, variant):
    z = _z(qp, theta, thetap, gains, a, qp_ref, variant)
    kv = gains.kv if variant == "corrected" else 1.0
    return -(kv * z + gains.k1 * _beta(theta, thetap, a)) / _gamma(theta, gains.k1, a)


def omega0_level(
    k1: float,
    a: float,
    constants: str = "corrected",
    singular_guard: float = DEFAULT_SINGULAR_GUARD,
) -> float:
    """Level of Omega_0 (eq. 17), corrected: V0 < (1 - cos theta_c)/(1+a) with theta_c the
    :func:`certified_tilt` of the guarded law (eq. 17 has theta_tilde, where the guard has
    already stopped the law). The printed constant is the paper's 1 - cos theta_tilde, too
    large by the factor 1+a."""
    a = finite_real(a, "a", positive=True)
    if constants == "corrected":
        return (1.0 - math.cos(certified_tilt(k1, singular_guard))) / (1.0 + a)
    if constants == "printed":
        return 1.0 - math.cos(theta_tilde(k1))
    raise ValueError(f"constants must be 'corrected' or 'printed'; got {constants!r}")


def omega1_level(
    gains: LFBGains,
    a: float,
    constants: str = "corrected",
    singular_guard: float = DEFAULT_SINGULAR_GUARD,
) -> float:
    """Level K of Omega_1 (eq. 18): V1 < kd times the Omega_0 level."""
    return gains.kd * omega0_level(gains.k1, a, constants, singular_guard)


class LFBController:
    """The LFB law as a controller: physical state (x, xdot, theta, thetadot) and a speed
    reference (m/s) in, total wheel torque (N m) out.

    Parameters
    ----------
    params : RobotParams
        The robot the law is designed for (its a, delta, b and scales).
    gains : LFBGains
    variant : {"corrected", "printed"}
        The corrected law of docs/errata.md (default) or the law as printed.
    singular_guard : float
        The law returns status SINGULAR and torque 0 where |1 - k1 cos^2 theta| is below it.
    """

    def __init__(
        self,
        params: RobotParams,
        gains: LFBGains,
        *,
        variant: str = "corrected",
        singular_guard: float = DEFAULT_SINGULAR_GUARD,
    ) -> None:
        if variant not in VARIANTS:
            raise ValueError(f"variant must be one of {VARIANTS}; got {variant!r}")
        singular_guard = _singular_guard(singular_guard)
        if math.isfinite(singular_guard) and 0.0 < singular_guard >= gains.k1 - 1.0:
            raise ValueError(
                f"k1 must be greater than {1.0 + singular_guard:.15g} (1 + the law's "
                f"singularity guard; closer to 1 the law is singular near upright); "
                f"got {gains.k1:.15g}"
            )
        if not (math.isfinite(singular_guard) and 0.0 < singular_guard < gains.k1 - 1.0):
            raise ValueError(
                f"singular_guard must be in (0, k1 - 1 = {gains.k1 - 1.0:g}); got {singular_guard}"
            )
        self.params = params
        self.gains = gains
        self.variant = variant
        self.singular_guard = float(singular_guard)
        self.name = "LFB" if variant == "corrected" else "LFB (printed)"

    @property
    def theta_tilde(self) -> float:
        """The singularity arccos(1/sqrt(k1)) of the design, rad."""
        return self.gains.theta_tilde

    @property
    def certified_tilt(self) -> float:
        """Tilt bound of the certified set, rad: where the guard stops the law."""
        return certified_tilt(self.gains.k1, self.singular_guard)

    def describe(self) -> dict:
        """The gains, the certified tilt (deg) and the variant, for reports and JSON."""
        g = self.gains
        return {
            "k1": g.k1,
            "kd": g.kd,
            "kv": g.kv,
            "kw": g.kw,
            "theta_tilde_deg": math.degrees(g.theta_tilde),
            "certified_tilt_deg": math.degrees(self.certified_tilt),
            "variant": self.variant,
        }

    def _normalised(self, state, speed_ref):
        p = self.params
        state = np.asarray(state, dtype=float)
        qp = state[..., XDOT] / p.speed_scale
        thetap = state[..., THETADOT] * p.time_scale
        return state, qp, state[..., THETA], thetap, to_normalised_speed(p, speed_ref)

    def __call__(self, state, speed_ref: float = 0.0) -> ControlOutput:
        p, g = self.params, self.gains
        state, qp, theta, thetap, qp_ref = self._normalised(state, speed_ref)
        # Non-finite states are flagged by nonfinite_guard below; keep numpy quiet meanwhile.
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            c = np.cos(theta)
            singular = np.abs(1.0 - g.k1 * c * c) < self.singular_guard
            v = _law_v(qp, theta, thetap, g, p.a, qp_ref, self.variant)
            u = pfl_input(p, theta, thetap, v)
        torque = np.where(singular, 0.0, u * p.torque_scale)
        status = np.where(singular, ControlStatus.SINGULAR, ControlStatus.OK)
        torque, status = nonfinite_guard(state, torque, status)
        return ControlOutput(torque=torque, status=status.astype(np.int8))

    def singularity_margin(self, state):
        """|1 - k1 cos^2 theta| minus the guard: the law reports SINGULAR where this is
        negative (a smooth event function for adaptive integrators)."""
        c = np.cos(np.asarray(state, dtype=float)[..., THETA])
        return np.abs(1.0 - self.gains.k1 * c * c) - self.singular_guard

    def lyapunov(self, state, speed_ref: float = 0.0):
        """V1 at the physical states (dimensionless)."""
        _, qp, theta, thetap, qp_ref = self._normalised(state, speed_ref)
        with np.errstate(invalid="ignore", over="ignore"):
            return _v1(qp, theta, thetap, self.gains, self.params.a, qp_ref, self.variant)

    def omega0_level(self, constants: str = "corrected") -> float:
        """Level of Omega_0 for this k1 and this guard."""
        return omega0_level(self.gains.k1, self.params.a, constants, self.singular_guard)

    def omega1_level(self, constants: str = "corrected") -> float:
        """K of Omega_1 for these gains and this guard."""
        return omega1_level(self.gains, self.params.a, constants, self.singular_guard)

    def in_region(self, state, speed_ref: float = 0.0, constants: str = "corrected"):
        """True where the state lies in Omega_1: |theta| < the certified tilt and V1 < K.

        With the corrected constants every state in Omega_1 is certified to converge (V1 does
        not increase and V1 < K keeps |theta| below the certified tilt, where the guarded law
        acts). ``constants="printed"`` applies the paper's set (|theta| < theta_tilde and its
        larger level), which certifies states that are not safe.
        """
        state = real_array(state, "state", last=4, finite=False)
        speed_ref = finite_real(speed_ref, "speed_ref", "m/s")
        tilt = self.certified_tilt if constants == "corrected" else self.theta_tilde
        inside = np.abs(state[..., THETA]) < tilt
        with np.errstate(invalid="ignore"):
            return inside & (self.lyapunov(state, speed_ref) < self.omega1_level(constants))
