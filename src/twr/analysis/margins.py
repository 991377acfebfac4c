"""Classical stability margins of a linear (or linearised) state-feedback loop, and stability
thresholds by bisection.

The loop is broken at the plant input: with the upright linearisation dz/dt = A z + B T on
z = (xdot - xdot_ref, theta, thetadot) and the law T = -K z, the loop transfer function is
L(s) = K (sI - A)^-1 B. From it python-control's :func:`control.stability_margins` gives the
gain margin (the one closest to 0 dB; the upright is open-loop unstable, so the relevant one
is often a *lower* margin, a negative number of dB), the phase margin and the minimum of
|1 + L(jw)| (the return difference). The delay margin is the smallest phase margin divided by
its crossover frequency: the transport delay (s) that puts a closed-loop pole on the
imaginary axis.

Kalman's inverse-optimality condition: a stabilising single-input gain K is an LQR gain for
some Q >= 0 and R > 0 if and only if |1 + L(jw)| >= 1 at every frequency, so a loop with
``min_return_difference < 1`` is not an LQR for any weights.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable
from dataclasses import asdict, dataclass

import numpy as np

from twr.params import RobotParams, finite_real, real_array
from twr.plants.model import THETA, THETADOT, XDOT

__all__ = [
    "Margins",
    "loop_gain",
    "loop_transfer",
    "loop_margins",
    "controller_margins",
    "bisect_threshold",
]


@dataclass(frozen=True)
class Margins:
    """Stability margins of one loop (see the module docstring).

    Attributes
    ----------
    gain_margin_db : float
        python-control's gain margin (closest to 0 dB), dB; inf if the phase never crosses
        -180 degrees. Negative: the loop goes unstable when the gain is *reduced* by it.
    lower_gain_margin_db, upper_gain_margin_db : float
        The largest gain reduction (<= 0 dB, -inf if none destabilises) and the smallest gain
        increase (>= 0 dB, inf if none) that destabilise the loop, dB.
    phase_margin_deg : float
        Smallest phase margin over the gain crossovers, degrees (inf if |L| never crosses 1).
    delay_margin_s : float
        Smallest transport delay that destabilises the loop, s.
    min_return_difference : float
        min over w of |1 + L(jw)| (1 / peak sensitivity), dimensionless.
    crossover_rad_s : float
        Gain crossover frequency of the phase margin, rad/s.
    closed_loop_stable : bool
        Whether A - B K is Hurwitz (margins of an unstable loop mean nothing).
    """

    gain_margin_db: float
    lower_gain_margin_db: float
    upper_gain_margin_db: float
    phase_margin_deg: float
    delay_margin_s: float
    min_return_difference: float
    crossover_rad_s: float
    closed_loop_stable: bool

    def to_dict(self) -> dict:
        """Plain dict of the fields (JSON-able; infinities become null on output)."""
        return asdict(self)


def loop_gain(params: RobotParams, controller, eps: float = 1e-6) -> np.ndarray:
    """Gain K (N m per unit of z) of ``controller`` linearised at the upright at rest, by
    central differences of its torque in (xdot, theta, thetadot); exact for a linear law.
    A linear controller (with attribute ``K`` on z, no position feedback) returns its K."""
    eps = finite_real(eps, "eps", positive=True, high=0.1)
    K = getattr(controller, "K", None)
    if K is not None and not getattr(controller, "include_position", False):
        return np.asarray(K, dtype=float).reshape(-1)
    cols = (XDOT, THETA, THETADOT)
    out = np.empty(3)
    for j, c in enumerate(cols):
        e = np.zeros(4)
        e[c] = eps
        tp = float(np.asarray(controller(e).torque))
        tm = float(np.asarray(controller(-e).torque))
        out[j] = -(tp - tm) / (2 * eps)
    return out


def _gain(K) -> np.ndarray:
    """K as 3 finite gains on (speed error, pitch, pitch rate)."""
    K = real_array(K, "K", finite=False).reshape(-1)
    if K.shape != (3,) or not np.all(np.isfinite(K)):
        raise ValueError(f"K must hold 3 finite gains on (speed error, pitch, pitch rate); got {K}")
    return K


def loop_transfer(params: RobotParams, K, plant: str = "paper"):
    """The loop transfer function L(s) = K (sI - A)^-1 B (python-control state space)."""
    import control

    from twr.controllers.lqr import reduced_linearisation

    A, B = reduced_linearisation(params, plant=plant)
    K = _gain(K).reshape(1, -1)
    return control.ss(A, B, K, np.zeros((1, 1)))


def _db(x: float) -> float:
    return 20.0 * math.log10(x) if x > 0 else -math.inf


def loop_margins(params: RobotParams, K, plant: str = "paper") -> Margins:
    """:class:`Margins` of the state feedback T = -K z on the upright linearisation of
    ``params``."""
    import control

    from twr.controllers.lqr import reduced_linearisation

    K = _gain(K)
    A, B = reduced_linearisation(params, plant=plant)
    with np.errstate(all="ignore"):
        closed = A - B @ K.reshape(1, -1)
    if not np.all(np.isfinite(closed)):  # numpy's own words would be "must not contain infs"
        raise ValueError(f"K = {K.tolist()} overflows the closed loop A - B K: gains too large")
    try:
        stable = bool(np.max(np.linalg.eigvals(closed).real) < 0)
        with warnings.catch_warnings(), np.errstate(all="ignore"):
            # python-control compares NaN frequencies for gains of tiny magnitude (a subnormal
            # --kw); the margins it then returns are judged below, not its warnings printed
            warnings.simplefilter("ignore", RuntimeWarning)
            L = control.ss2tf(loop_transfer(params, K, plant))
            gm, pm, sm, _, _, _ = control.stability_margins(L)
            gms, pms, sms, _, wcs, _ = control.stability_margins(L, returnall=True)
    except (np.linalg.LinAlgError, ValueError, IndexError) as exc:  # IndexError: python-control
        raise ValueError(
            f"K = {K.tolist()}: the margins of this loop cannot be computed in double "
            f"precision ({type(exc).__name__}); gains this large or small are out of reach"
        ) from None
    gms = np.asarray(gms, dtype=float)
    lower = gms[gms < 1]
    upper = gms[gms > 1]
    pms, wcs = np.asarray(pms, dtype=float), np.asarray(wcs, dtype=float)
    ok = wcs > 0
    delays = np.where(pms[ok] > 0, np.radians(pms[ok]) / wcs[ok], 0.0)
    k = int(np.argmin(delays)) if delays.size else -1
    # the return difference at w -> 0 and w -> inf too (stability_margins keeps local minima)
    w_ends = np.array([1e-9, 1e9])
    ends = np.abs(1.0 + np.array([complex(L(1j * w)) for w in w_ends]))
    sm_all = np.concatenate([np.atleast_1d(np.asarray(sms, dtype=float)), ends])
    return Margins(
        gain_margin_db=_db(float(gm)) if math.isfinite(gm) else math.inf,
        lower_gain_margin_db=_db(float(lower.max())) if lower.size else -math.inf,
        upper_gain_margin_db=_db(float(upper.min())) if upper.size else math.inf,
        phase_margin_deg=float(pm),
        delay_margin_s=float(delays[k]) if k >= 0 else math.inf,
        min_return_difference=float(np.min(sm_all)),
        crossover_rad_s=float(wcs[ok][k]) if k >= 0 else math.nan,
        closed_loop_stable=stable,
    )


def controller_margins(params: RobotParams, controller, plant: str = "paper") -> dict:
    """Margins of ``controller``'s loop linearised on ``plant`` as the JSON keys
    ``gain_margin_db``, ``phase_margin_deg``, ``delay_margin_s``, ``min_return_difference``
    (and the others of :class:`Margins`), plus ``linear_gain_K``."""
    K = loop_gain(params, controller)
    return {**loop_margins(params, K, plant).to_dict(), "linear_gain_K": [float(k) for k in K]}


def bisect_threshold(
    stable: Callable[[float], bool], lo: float, hi: float, *, rtol: float = 1e-3
) -> float:
    """The value (between ``lo`` and ``hi``) where the predicate ``stable`` changes from true
    at ``lo`` to false at ``hi``, by bisection until the bracket is within ``rtol`` of it;
    returns the bracket's midpoint. Raises ValueError if the ends do not bracket a change."""
    lo, hi = finite_real(lo, "lo"), finite_real(hi, "hi")
    rtol = finite_real(rtol, "rtol", positive=True, high=1.0)
    if lo == hi:
        raise ValueError(f"bisect_threshold: need lo != hi; got {lo}, {hi}")
    if not stable(lo) or stable(hi):
        raise ValueError(
            f"bisect_threshold: the predicate must hold at lo = {lo:g} and fail at hi = {hi:g}"
        )
    while abs(hi - lo) > rtol * max(abs(lo), abs(hi)) / 2:
        mid = 0.5 * (lo + hi)
        if stable(mid):
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)
