"""Gain design for the LFB law from its linearised closed loop (derivation section 6).

At the upright the closed-loop characteristic polynomial of (q', theta, theta') in
normalised time, multiplied by (1+a)(k1-1), is

    (1+a)(k1-1) s^3 + kv (1+a)(kw (k1-1) + kd) s^2 + s + kv kw.

Its s^1 coefficient does not depend on the gains, so the sum of pairwise products of the
poles is fixed at 1/((1+a)(k1-1)) and no gains make every mode decay faster than
sigma = 1/sqrt(3 (1+a)(k1-1)) (normalised time). A triple pole at -sigma reaches the bound.
"""

from __future__ import annotations

import math

import numpy as np

from .controllers.lfb import LFBGains, k1_for_theta_tilde
from .params import RobotParams

__all__ = [
    "lfb_characteristic_polynomial",
    "lfb_physical_polynomial",
    "lfb_poles",
    "slowest_rate_bound",
    "design_lfb",
    "paper_scaling_gains",
    "DEFAULT_THETA_TILDE_DEG",
]

#: Default certified tilt of the gain presets, degrees: it certifies the paper's 85 degree start.
DEFAULT_THETA_TILDE_DEG = 86.0


def lfb_characteristic_polynomial(params: RobotParams, gains: LFBGains) -> np.ndarray:
    """Coefficients (highest power first) of the linearised LFB loop in normalised time,
    scaled by (1+a)(k1-1) as in the derivation."""
    a, k1, kd, kv, kw = params.a, gains.k1, gains.kd, gains.kv, gains.kw
    return np.array([(1 + a) * (k1 - 1), kv * (1 + a) * (kw * (k1 - 1) + kd), 1.0, kv * kw])


def lfb_physical_polynomial(params: RobotParams, gains: LFBGains) -> np.ndarray:
    """The same polynomial in physical time (s = s_tau sqrt(g/l)), monic, per second."""
    c = lfb_characteristic_polynomial(params, gains)
    w = 1.0 / params.time_scale
    return np.array([1.0, c[1] / c[0] * w, c[2] / c[0] * w**2, c[3] / c[0] * w**3])


def lfb_poles(params: RobotParams, gains: LFBGains) -> np.ndarray:
    """Linearised closed-loop poles of the LFB loop, 1/s."""
    return np.roots(lfb_physical_polynomial(params, gains))


def slowest_rate_bound(params: RobotParams, k1: float) -> float:
    """Largest decay rate any LFB gains can give every linear mode, 1/s:
    sqrt(g/l) / sqrt(3 (1+a)(k1-1))."""
    return 1.0 / math.sqrt(3.0 * (1.0 + params.a) * (k1 - 1.0)) / params.time_scale


def design_lfb(params: RobotParams, theta_tilde: float | None = None, *, k1: float | None = None,
               kv: float = 1.0) -> LFBGains:
    """Gains that certify |theta| < theta_tilde (rad) and put the linearised closed loop at a
    triple pole -sigma, the fastest the structure allows (:func:`slowest_rate_bound`).

    Matching (s + sigma)^3 with the polynomial above gives kv kw = sigma/3 and
    kv kd = 8 sigma (k1 - 1)/3 in normalised time. Give either ``theta_tilde`` or ``k1``.
    """
    if (theta_tilde is None) == (k1 is None):
        raise ValueError("give exactly one of theta_tilde (rad) and k1")
    if k1 is None:
        k1 = k1_for_theta_tilde(theta_tilde)
    sigma = 1.0 / math.sqrt(3.0 * (1.0 + params.a) * (k1 - 1.0))
    return LFBGains(k1=k1, kd=8.0 * sigma * (k1 - 1.0) / (3.0 * kv), kv=kv, kw=sigma / (3.0 * kv))


def paper_scaling_gains(params: RobotParams, theta_tilde: float | None = None) -> LFBGains:
    """The paper's scaling (kv = 1, kw = 1/(1+a)^2) with k1 from ``theta_tilde`` (rad, default
    86 degrees) and the kd that makes the slowest linear mode fastest under that scaling."""
    from scipy.optimize import minimize_scalar

    if theta_tilde is None:
        theta_tilde = math.radians(DEFAULT_THETA_TILDE_DEG)
    k1 = k1_for_theta_tilde(theta_tilde)

    def slowest(log_kd: float) -> float:
        gains = LFBGains.paper_scaling(params, k1, math.exp(log_kd))
        return float(np.max(np.roots(lfb_characteristic_polynomial(params, gains)).real))

    best = minimize_scalar(slowest, bounds=(math.log(1e-4), math.log(1e5)), method="bounded",
                           options={"xatol": 1e-10})
    return LFBGains.paper_scaling(params, k1, math.exp(best.x))
