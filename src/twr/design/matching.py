"""The three matchings of the paper's comparisons (Section IV), automated.

Each matching tunes one scalar of a linear controller so that one quantity equals the LFB
loop's, by root finding (never by hand), and returns a :class:`MatchResult` with the matched
quantity, its target, what was achieved, the residual and the tolerance:

- :func:`match_settling_time` (the paper's "same settling time", from 85 degrees): the LQR
  speed weight ``q_speed`` such that the loop settles when the LFB loop does. Candidates are
  simulated as one batch per round (grid bracketing, then a finer grid in the bracket).
- :func:`match_polynomial` ("same closed-loop polynomial"): the linear gain whose closed
  loop on the upright linearisation has the LFB loop's characteristic polynomial (Ackermann).
- :func:`match_initial_torque` ("same initial control demand", from 86 degrees): the LQR
  torque weight ``r`` such that both laws demand the same torque at t = 0 (Brent's method on
  the closed-form LQR torque).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import brentq

from twr.analysis.metrics import SETTLING_BAND, settling_time_pitch, settling_time_speed
from twr.controllers.lfb import LFBController
from twr.controllers.lqr import LQRController, gain_for_polynomial, lqr_gain, reduced_linearisation
from twr.design import LQR_BASE_WEIGHTS, lfb_physical_polynomial, lqr_family
from twr.params import RobotParams, finite_real
from twr.plants.model import THETA, dynamics
from twr.sim.batching import Group, simulate_groups
from twr.sim.simulate import SimStatus, Trajectory, simulate_substepped

__all__ = [
    "MatchResult",
    "loop_settling_time",
    "SETTLING_QUANTITIES",
    "match_settling_time",
    "match_polynomial",
    "match_initial_torque",
    "numerical_closed_loop_polynomial",
]

#: Which settling time "the same settling time" means: ``loop`` = the later of the pitch's and
#: the speed's 2 % settling times (every state settled, the default); ``pitch`` = the pitch's.
SETTLING_QUANTITIES = ("loop", "pitch")


@dataclass
class MatchResult:
    """Outcome of one matching procedure.

    Attributes
    ----------
    name : str
        ``settling_time``, ``polynomial`` or ``initial_torque``.
    quantity, unit : str
        What was matched and its unit.
    target, achieved : float
        The LFB loop's value and the tuned linear loop's value.
    residual : float
        ``achieved - target`` (for the polynomial, the largest relative coefficient error).
    tolerance : float
        |residual| <= tolerance counts as matched.
    parameter : str
        The tuned scalar (e.g. ``q_speed``), and ``value`` its value.
    controller : LQRController
        The tuned linear controller.
    evaluations : int
        How many candidate loops were evaluated.
    """

    name: str
    quantity: str
    unit: str
    target: float
    achieved: float
    residual: float
    tolerance: float
    parameter: str
    value: float
    controller: LQRController
    evaluations: int
    details: dict = field(default_factory=dict)

    @property
    def matched(self) -> bool:
        return bool(math.isfinite(self.residual) and abs(self.residual) <= self.tolerance)

    def to_dict(self) -> dict:
        """JSON-friendly summary (numbers and strings only)."""
        d = {
            k: getattr(self, k)
            for k in (
                "name",
                "quantity",
                "unit",
                "target",
                "achieved",
                "residual",
                "tolerance",
                "parameter",
                "value",
                "evaluations",
            )
        }
        d["matched"] = self.matched
        d["gain_K"] = [float(k) for k in self.controller.K]
        d.update({k: v for k, v in self.details.items() if isinstance(v, int | float | str)})
        return d


def loop_settling_time(
    traj: Trajectory,
    quantity: str = "loop",
    band: float = SETTLING_BAND,
    speed_band_m_s: float | None = None,
):
    """Settling time (s) of one member: see :data:`SETTLING_QUANTITIES`; NaN if it did not
    complete or did not settle within the horizon. The speed's band is ``band`` of its
    transient (relative, the default) or, with ``speed_band_m_s``, that many m/s."""
    if quantity not in SETTLING_QUANTITIES:
        raise ValueError(f"quantity must be one of {SETTLING_QUANTITIES}; got {quantity!r}")
    if traj.status != SimStatus.COMPLETED:
        return math.nan
    pitch = settling_time_pitch(traj, band)
    if quantity == "pitch":
        return pitch
    speed = settling_time_speed(traj, band, speed_band_m_s)
    return max(pitch, speed) if math.isfinite(pitch) and math.isfinite(speed) else math.nan


def _family_gains(params, parameter, values, base):
    rows = []
    for v in values:
        w = {**base, parameter: float(v)}
        K, _, _ = lqr_gain(params, (w["q_speed"], w["q_pitch"], w["q_rate"]), w["r"])
        rows.append(np.asarray(K).reshape(-1))
    return np.array(rows)


def match_settling_time(
    params: RobotParams,
    lfb: LFBController,
    *,
    theta0: float,
    t_final: float,
    dt: float = 2e-3,
    record_every: int = 25,
    quantity: str = "loop",
    band: float = SETTLING_BAND,
    parameter: str = "q_speed",
    bounds: tuple[float, float] = (0.3, 30.0),
    n_grid: int = 24,
    rounds: int = 2,
    base_weights: dict | None = None,
) -> MatchResult:
    """Tune the LQR weight ``parameter`` (log-spaced in ``bounds``) so that the LQR loop from
    rest at pitch ``theta0`` (rad) settles (``quantity``, :func:`loop_settling_time`) when the
    LFB loop does.

    Round 1 simulates the LFB loop and ``n_grid`` candidates as one batch; the bracket in
    which the settling-time difference changes sign is refined by a finer grid in each further
    round. The candidate with the smallest |difference| is returned; the tolerance is two
    output samples (``2 dt record_every``) or 1 % of the target, whichever is larger.
    Trajectories of the LFB loop and of the chosen candidate are in ``details["traj_lfb"]``
    and ``details["traj_lqr"]``.
    """
    base = {**LQR_BASE_WEIGHTS, **(base_weights or {})}
    x0 = np.array([0.0, 0.0, theta0, 0.0])
    sim = dict(t_final=t_final, dt=dt, record_every=record_every)
    grid = np.geomspace(*bounds, n_grid)
    tried_v, tried_f, trajs = [], [], []
    target = math.nan
    traj_lfb = None
    evaluations = substepped = 0
    lo, hi = math.log(bounds[0]), math.log(bounds[1])
    for rnd in range(rounds):
        K = _family_gains(params, parameter, grid, base)
        groups = [Group(LQRController(params, k), x0) for k in K]
        if rnd == 0:
            groups.insert(0, Group(lfb, x0))
        runs = [tr[0] for tr in simulate_groups(params, groups, **sim)]
        # a candidate RK4 cannot integrate at dt runs at a finer step, not as "not settled"
        for i, tr in enumerate(runs):
            if tr.status == SimStatus.NUMERICAL:
                runs[i] = simulate_substepped(
                    params=params, controller=groups[i].controller, initial_state=x0, **sim
                )
                substepped += 1
        evaluations += len(grid)
        offset = 0
        if rnd == 0:
            traj_lfb = runs[0]
            target = loop_settling_time(traj_lfb, quantity, band)
            offset = 1
            if not math.isfinite(target):
                break
        for i, v in enumerate(grid):
            tried_v.append(float(v))
            tried_f.append(loop_settling_time(runs[i + offset], quantity, band) - target)
            trajs.append(runs[i + offset])
        order = np.argsort(tried_v)
        v_sorted = np.array(tried_v)[order]
        f_sorted = np.array(tried_f)[order]
        ok = np.isfinite(f_sorted)
        idx = np.nonzero(ok[:-1] & ok[1:] & (np.sign(f_sorted[:-1]) != np.sign(f_sorted[1:])))[0]
        if idx.size == 0:
            break
        j = idx[np.argmin(np.abs(f_sorted[idx]) + np.abs(f_sorted[idx + 1]))]
        lo, hi = math.log(v_sorted[j]), math.log(v_sorted[j + 1])
        grid = np.exp(np.linspace(lo, hi, n_grid + 2)[1:-1])
    f = np.array(tried_f) if tried_f else np.array([math.nan])
    best = int(np.nanargmin(np.abs(f))) if np.any(np.isfinite(f)) else 0
    value = tried_v[best] if tried_v else math.nan
    controller = lqr_family(params, **{**base, parameter: value}) if tried_v else lqr_family(params)
    tol = max(2 * dt * record_every, 0.01 * target) if math.isfinite(target) else math.nan
    residual = float(f[best]) if tried_v else math.nan
    return MatchResult(
        name="settling_time",
        quantity=f"{quantity} settling time ({band:.0%} band) from {math.degrees(theta0):g} deg",
        unit="s",
        target=target,
        achieved=target + residual,
        residual=residual,
        tolerance=tol,
        parameter=parameter,
        value=value,
        controller=controller,
        evaluations=evaluations,
        details={
            "traj_lfb": traj_lfb,
            "traj_lqr": trajs[best] if trajs else None,
            "bracket_low": math.exp(lo),
            "bracket_high": math.exp(hi),
            "candidates": np.array(tried_v),
            "differences": np.array(tried_f),
            "substepped": substepped,
        },
    )


#: Largest step of the central differences: past it the linearisation is no longer local.
MAX_EPS = 0.1


def numerical_closed_loop_polynomial(params: RobotParams, controller, eps: float = 1e-6):
    """Monic characteristic polynomial (per second) of the closed loop of ``controller`` on
    ``params``, linearised numerically at the upright on (xdot, theta, thetadot) by central
    differences of the nonlinear plant and law (an independent check of the symbolic one)."""
    eps = finite_real(eps, "eps", positive=True, high=MAX_EPS)
    n = 3
    J = np.zeros((n, n))
    cols = [1, 2, 3]
    for j in range(n):
        e = np.zeros(4)
        e[cols[j]] = eps
        fp = dynamics(params, e, controller(e).torque)
        fm = dynamics(params, -e, controller(-e).torque)
        J[:, j] = ((fp - fm) / (2 * eps))[cols]
    return np.real(np.poly(np.linalg.eigvals(J)))


def match_polynomial(params: RobotParams, lfb: LFBController) -> MatchResult:
    """The linear gain whose closed loop has the LFB loop's linearised characteristic
    polynomial (:func:`twr.design.lfb_physical_polynomial`), by Ackermann's formula.

    The residual is the largest relative error of the closed loop's coefficients; the details
    also give the same error for the LFB loop linearised numerically (central differences),
    which checks the symbolic polynomial itself.
    """
    target = lfb_physical_polynomial(params, lfb.gains)
    K = gain_for_polynomial(params, target)
    A, B = reduced_linearisation(params)
    achieved = np.real(np.poly(np.linalg.eigvals(A - B @ K)))
    scale = np.maximum(np.abs(target), 1e-300)
    residual = float(np.max(np.abs(achieved - target) / scale))
    numeric = numerical_closed_loop_polynomial(params, lfb)
    ctrl = LQRController(params, K, name="linear (same polynomial)")
    return MatchResult(
        name="polynomial",
        quantity="closed-loop characteristic polynomial coefficients",
        unit="relative",
        target=float(np.max(np.abs(target))),
        achieved=float(np.max(np.abs(achieved))),
        residual=residual,
        tolerance=1e-8,
        parameter="K (Ackermann)",
        value=math.nan,
        controller=ctrl,
        evaluations=1,
        details={
            "target_coefficients": target,
            "achieved_coefficients": achieved,
            "lfb_numeric_coefficients": numeric,
            "lfb_numeric_residual": float(np.max(np.abs(numeric - target) / scale)),
            "poles": np.roots(target),
        },
    )


def match_initial_torque(
    params: RobotParams,
    lfb: LFBController,
    *,
    theta0: float,
    parameter: str = "r",
    bounds: tuple[float, float] = (1e-10, 1e4),
    base_weights: dict | None = None,
    rtol: float = 1e-9,
) -> MatchResult:
    """Tune the LQR weight ``parameter`` so that the LQR's torque at rest at pitch ``theta0``
    (rad), -K z0, equals the LFB law's there; Brent's method on log(parameter) after a
    bracketing scan. Tolerance: 1e-6 of the target torque."""
    base = {**LQR_BASE_WEIGHTS, **(base_weights or {})}
    x0 = np.array([0.0, 0.0, theta0, 0.0])
    out = lfb(x0)
    target = float(out.torque)
    if int(out.status) != 0 or not math.isfinite(target):
        raise ValueError(f"the LFB law is singular at {math.degrees(theta0):g} deg")
    evaluations = 0

    def torque(log_v):
        nonlocal evaluations
        evaluations += 1
        K = _family_gains(params, parameter, [math.exp(log_v)], base)[0]
        return float(-(K[1] * x0[THETA]))

    grid = np.linspace(math.log(bounds[0]), math.log(bounds[1]), 29)
    diffs = np.array([torque(g) - target for g in grid])
    idx = np.nonzero(np.sign(diffs[:-1]) != np.sign(diffs[1:]))[0]
    if idx.size == 0:
        best = int(np.argmin(np.abs(diffs)))
        log_v = grid[best]
    else:
        j = idx[0]
        log_v = brentq(lambda g: torque(g) - target, grid[j], grid[j + 1], rtol=rtol, xtol=1e-14)
    value = math.exp(log_v)
    achieved = torque(log_v)
    controller = lqr_family(params, **{**base, parameter: value})
    return MatchResult(
        name="initial_torque",
        quantity=f"torque at t = 0 from {math.degrees(theta0):g} deg",
        unit="N m",
        target=target,
        achieved=achieved,
        residual=achieved - target,
        tolerance=1e-6 * abs(target),
        parameter=parameter,
        value=value,
        controller=controller,
        evaluations=evaluations,
    )
