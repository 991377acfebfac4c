"""A certified region of attraction of the LQR loop by sums of squares, beside the LFB's
analytic Omega_1 (:mod:`twr.analysis.region`).

The LQR feeds back z = (xdot - xdot_ref, theta, thetadot) (:mod:`twr.controllers.lqr`; x enters
neither the law nor the dynamics, and a constant reference only shifts xdot, so one
certificate holds for every constant reference). The closed loop is polynomial in the five
variables (e, theta, w, s, h) = (xdot - xdot_ref, theta, thetadot, sin theta, 1 - cos theta)
once multiplied by D = -det(mass matrix) = (M l^2 + Ip)(r(M+m) + I/r) - M^2 l^2 r c^2, which is
positive for every theta (it exceeds Ip (r(M+m) + I/r) > 0). The law is linear in theta
itself, not in sin theta, so theta stays a variable and (s, h) are tied to it by constraints
that hold for every real theta:

- s^2 + (1 - h)^2 = 1,
- 1 - theta^2/2 <= cos theta <= 1 - theta^2/2 + theta^4/24,
- (sin theta - theta)^2 <= theta^6/36.

With V = z' P z / P_theta,theta (the LQR's Riccati P, scaled so that a rest tilt theta has
V = theta^2), the program for a level rho asks for SOS multipliers with

    -D Vdot - eps |z|^2 + lambda (V - rho) - sum_i tau_i g_i - mu h_circle   SOS,

lambda, tau_i SOS, mu free: then Vdot <= -eps |z|^2 / D < 0 on {V <= rho} minus the origin, and
{V <= rho} (an ellipsoid in z) is invariant and attracted to the upright. The largest rho is
found by bisection; the ellipsoid is kept within the fall angle. Every certificate is checked
afterwards (:func:`verify_gram` in exact arithmetic, :func:`verify_by_sampling` by dense
sampling and simulation); one that fails a check is reported as not verified.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from fractions import Fraction

import numpy as np

from twr.analysis import sos
from twr.analysis.region import Outcome, RoaResult
from twr.controllers.lqr import LQRController, reduced_linearisation
from twr.params import RobotParams, finite_real, real_array, whole_number
from twr.plants import get_plant
from twr.plants.model import THETA, THETADOT, XDOT
from twr.sim.simulate import SimStatus, simulate

__all__ = [
    "SOS_SOLVERS",
    "EPS_FRACTION",
    "SosCertificate",
    "closed_loop_polynomials",
    "certify_lqr",
    "verify_gram",
    "verify_by_sampling",
    "lyapunov_derivative",
    "certified_mask",
    "compare_with_roa",
    "lfb_rest_tilt_deg",
    "lfb_compare_with_roa",
]

#: The open SDP solvers the program can use (cvxpy names); the first is the default.
SOS_SOLVERS = ("CLARABEL", "SCS")

#: eps of the decrease condition Vdot <= -eps |z|^2 / D, as a fraction of the smallest
#: eigenvalue of -(P A + A' P) on the linearisation: a strict decrease that the linear part
#: leaves room for.
EPS_FRACTION = 0.01

#: The bisection on rho stops when the bracket is this narrow (relative).
RHO_REL_TOL = 1e-2

#: The sampled check allows V to rise from one integration step to the next by this many
#: ulps of the level: the rounding of z' P z near it (a real rise is of the order dt * eps |z|^2,
#: 1e-7 of the level and more).
V_RISE_ULPS = 64

#: A level counts as feasible when the program's smallest Gram eigenvalue t (which it
#: maximises, at most 1) exceeds this: below it, solver tolerance (1e-8) could fake a PSD Gram.
MIN_GRAM_MARGIN = 1e-7

E, TH, W, S, H = range(5)  # the variables of the polynomials
N_VARS = 5
ODD_VARS = (E, TH, W, S)  # the variables that change sign when the robot is mirrored


@dataclass
class SosCertificate:
    """The certified set {z : z' P z <= rho}, z = (xdot - xdot_ref, theta, thetadot) in (m/s,
    rad, rad/s), of one LQR on one plant, with how it was found and checked."""

    plant: str
    law: str
    P: np.ndarray  #: V's matrix on z, scaled so that P[1, 1] = 1 (V of a rest tilt is theta^2)
    rho: float  #: the certified level, rad^2 (0 when no level was certified)
    degree: int
    solver: str
    solve_time_s: float
    eps: float
    bisection: dict  #: steps, the feasible and infeasible levels bracketing rho, the domain cap
    torque_limit: float | None = None  #: N m, the saturation certified (None: no limit)
    gram: dict = field(default_factory=dict)  #: the exact check (:func:`verify_gram`)
    sampling: dict = field(default_factory=dict)  #: the sampled check (:func:`verify_by_sampling`)
    multipliers: dict = field(default_factory=dict, repr=False)

    @property
    def certified_tilt_deg(self) -> float:
        """Largest rest tilt (xdot = xdot_ref, thetadot = 0) inside the set, deg."""
        return math.degrees(math.sqrt(max(self.rho, 0.0)))

    @property
    def slice_area_deg2_s(self) -> float:
        """Area of the set's slice at xdot = xdot_ref in the (theta, thetadot) plane, deg^2/s."""
        sub = self.P[1:, 1:]
        return math.pi * self.rho / math.sqrt(np.linalg.det(sub)) * math.degrees(1) ** 2

    @property
    def verified_by_sampling(self) -> bool:
        return bool(self.sampling.get("passed", False))

    @property
    def verified(self) -> bool:
        """Certified: a level was found, its Gram matrices are exactly positive definite and
        the sampled check passed."""
        return self.rho > 0 and bool(self.gram.get("passed")) and self.verified_by_sampling

    def V(self, z) -> np.ndarray:
        z = np.asarray(z, dtype=float)
        return np.einsum("...i,ij,...j->...", z, self.P, z)

    @classmethod
    def from_dict(cls, d: dict) -> SosCertificate:
        """The certificate of :meth:`to_dict` (for figures built from saved results)."""
        return cls(
            plant=d["plant"], law=d["law"], P=np.asarray(d["P"], dtype=float),
            rho=float(d["rho_rad2"]), degree=int(d["lyapunov_degree"]), solver=d["solver"],
            solve_time_s=float(d["solve_time_s"]), eps=float(d["eps"]),
            bisection=dict(d["bisection"]), gram=dict(d["gram"]), sampling=dict(d["sampling"]),
            torque_limit=d.get("torque_limit_Nm"),
        )  # fmt: skip

    def to_dict(self) -> dict:
        return {
            "plant": self.plant,
            "law": self.law,
            "lyapunov_degree": self.degree,
            "torque_limit_Nm": self.torque_limit,
            "rho_rad2": self.rho,
            "certified_tilt_deg": self.certified_tilt_deg,
            "slice_area_deg2_s": self.slice_area_deg2_s,
            "solver": self.solver,
            "solve_time_s": self.solve_time_s,
            "eps": self.eps,
            "bisection": self.bisection,
            "gram": self.gram,
            "sampling": {k: v for k, v in self.sampling.items()},
            "verified_by_sampling": self.verified_by_sampling,
            "verified": self.verified,
            "P": self.P.tolist(),
        }


def _exact(params: RobotParams) -> dict[str, Fraction]:
    return {k: Fraction(getattr(params, k)) for k in ("M", "m", "I", "Ip", "l", "r", "g")}


def closed_loop_polynomials(params: RobotParams, K, plant: str, torque=None):
    """(D, D edot, D thetaddot) of the loop T = -K z (or of the constant torque ``torque``,
    N m: a saturated motor) as exact polynomials in (e, theta, w, s, h), divided by D at the
    upright (so D is 1 there): eqs. 1-2 (or 1r-2) times -det."""
    K = real_array(K, "K").reshape(-1)
    if K.shape != (3,):
        raise ValueError(f"K must hold 3 gains on (speed error, pitch, pitch rate); got {K.shape}")
    if torque is not None:
        torque = finite_real(torque, "torque", "N m")
    model = get_plant(plant)  # eqs. 1-2 with the body's share eps of the motor torque
    model.require("body_reaction", "the SOS certificate")
    p = _exact(params)
    M, m, I, Ip, l, r, g = (p[k] for k in ("M", "m", "I", "Ip", "l", "r", "g"))
    x = [sos.Poly.variable(N_VARS, i, Fraction(1)) for i in range(N_VARS)]
    e, th, w, s, h = x
    c = 1 - h
    T = _command(K, x) if torque is None else sos.Poly.constant(N_VARS, Fraction(torque))
    eps = Fraction(model.body_reaction)
    body = T * (-eps) if eps else 0
    a11, a12, a21, a22 = M * l * c, M * l * l + Ip, r * (M + m) + I / r, M * l * r * c
    b1 = M * g * l * s + body
    b2 = T + M * l * r * s * w * w
    D = a12 * a21 - a11 * a22
    D0 = a12 * a21 - M * l * M * l * r
    return D * (1 / D0), (a12 * b2 - a22 * b1) * (1 / D0), (a21 * b1 - a11 * b2) * (1 / D0)


def _command(K, x) -> sos.Poly:
    """The unsaturated torque -K z (N m) as an exact polynomial."""
    k0, k1, k2 = (Fraction(float(v)) for v in np.asarray(K, dtype=float).reshape(-1))
    return -(k0 * x[E] + k1 * x[TH] + k2 * x[W])


def _scaled_P(controller: LQRController) -> np.ndarray:
    P = np.asarray(controller.P, dtype=float)
    return P / P[1, 1]


def _domain_rho(P: np.ndarray, fall_angle: float) -> float:
    """The largest level whose ellipsoid stays within |theta| < fall_angle (rad^2)."""
    return fall_angle**2 / np.linalg.inv(P)[1, 1]


def _eps(params, controller, P, plant) -> float:
    A, B = reduced_linearisation(params, False, plant)
    Acl = A - B @ controller.K.reshape(1, -1)
    return EPS_FRACTION * float(np.linalg.eigvalsh(-(P @ Acl + Acl.T @ P))[0])


def _even(m: tuple[int, ...]) -> bool:
    """Whether a monomial is even under (e, theta, w, s) -> -(e, theta, w, s), h -> h."""
    return sum(m[i] for i in ODD_VARS) % 2 == 0


def _parity_blocks(basis) -> list[list[tuple[int, ...]]]:
    """The basis split into its even and odd monomials. The loop is odd under the symmetry
    (the robot mirrored), so every polynomial of the program is even, and an even SOS
    polynomial has a block-diagonal Gram matrix on this split: two small blocks instead of
    one large one."""
    return [
        blk for blk in ([m for m in basis if _even(m)], [m for m in basis if not _even(m)]) if blk
    ]


#: The cases of a torque limit: the law unsaturated, and saturated at +T_max. The case
#: saturated at -T_max is the mirror image of the latter (the loop is odd under the mirror
#: (e, theta, w, s) -> -(e, theta, w, s) and V is even), so one program covers both.
CASES = ("linear", "saturated")


class _Program:
    """The SOS program of one loop with rho as a cvxpy parameter (compiled once); with a
    ``torque_limit`` (N m) the program of one of its :data:`CASES`."""

    def __init__(self, params, controller, plant, P, eps, solver, torque_limit=None, case=None):
        import cvxpy as cp  # the optional "sos" extra

        self.cp = cp
        self.solver = solver
        F = Fraction
        x = [sos.Poly.variable(N_VARS, i, F(1)) for i in range(N_VARS)]
        e, th, w, s, h = x
        z = [e, th, w]
        Pq = [[F(float(P[i, j])) for j in range(3)] for i in range(3)]
        self.V = sum((Pq[i][j] * z[i] * z[j] for i in range(3) for j in range(3)), sos.Poly(5))
        saturated = case == "saturated"
        torque = torque_limit if saturated else None
        D, De, Dw = closed_loop_polynomials(params, controller.K, plant, torque)
        f = [De, D * w, Dw]
        DVdot = sum((2 * Pq[i][j] * z[i] * f[j] for i in range(3) for j in range(3)), sos.Poly(5))
        self.fixed = -DVdot - F(eps) * (e * e + th * th + w * w)
        one = sos.Poly.constant(N_VARS, F(1))
        # Away from the origin (the saturated case) p may have a constant: the bases start
        # at degree 0 and the mirror symmetry does not split them.
        self.symmetric = not saturated
        low = 0 if saturated else 1
        # Each SOS term: (name, polynomial it multiplies, sign in p, its Gram basis). Without
        # saturation lambda has no constant (p vanishes at the origin, where V - rho = -rho).
        self.terms = [
            ("main", one, -1, sos.monomials(N_VARS, low, 3)),
            ("lambda", self.V - 0, +1, sos.monomials(N_VARS, low, 2)),
            # g(x) >= 0 for every real theta:
            ("cos_lower", th * th * F(1, 2) - h, -1, sos.monomials(N_VARS, 0, 2)),
            (
                "cos_upper",
                h - th * th * F(1, 2) + th**4 * F(1, 24),
                -1,
                sos.monomials(N_VARS, 0, 1),
            ),
            ("sin_taylor", th**6 * F(1, 36) - (s - th) * (s - th), -1, sos.monomials(N_VARS, 0, 0)),
        ]
        if torque_limit is not None:
            u = _command(controller.K, x) * (1 / F(torque_limit))  # -K z / T_max
            g = u - 1 if saturated else 1 - u * u
            # 1 - u^2 is 1 at the origin, where p vanishes: its multiplier has no constant.
            self.terms.append((case, g, -1, sos.monomials(N_VARS, low if saturated else 1, 2)))
        self.circle = s * s - 2 * h + h * h
        self.mu_monos = [m for m in sos.monomials(N_VARS, 0, 4) if _even(m) or saturated]
        idx = sos.MonomialIndex()
        for mono in self.fixed.terms:
            idx(mono)
        trip, self.blocks = {}, {}
        for name, g, _, basis in self.terms:
            self.blocks[name] = _parity_blocks(basis) if self.symmetric else [basis]
            for k, blk in enumerate(self.blocks[name]):
                trip[name, k] = sos.product_map(g, blk, idx)
                if name == "lambda":
                    trip["lambda_1", k] = sos.product_map(one, blk, idx)
        trip["mu"] = sos.free_map(self.circle, self.mu_monos, idx)
        A = {k: sos.to_matrix(t, idx) for k, t in trip.items()}
        c = sos.coefficient_vector(self.fixed, idx)
        self.rho = cp.Parameter(nonneg=True)
        self.t = cp.Variable()
        self.mu = cp.Variable(len(self.mu_monos))
        self.X = {
            (name, k): cp.Variable((len(blk), len(blk)), symmetric=True)
            for name, blks in self.blocks.items()
            for k, blk in enumerate(blks)
        }
        # main = fixed + lambda (V - rho) - sum tau_i g_i - mu circle, coefficient by coefficient
        lhs = 0
        rhs = c - A["mu"] @ self.mu
        for (name, k), X in self.X.items():
            v = cp.vec(X, order="C")
            if name == "main":
                lhs = lhs + A[name, k] @ v
            elif name == "lambda":
                rhs = rhs + A[name, k] @ v - self.rho * (A["lambda_1", k] @ v)
            else:
                rhs = rhs - A[name, k] @ v
        cons = [lhs == rhs, self.t <= 1]
        cons += [X - self.t * np.eye(X.shape[0]) >> 0 for X in self.X.values()]
        self.problem = cp.Problem(cp.Maximize(self.t), cons)

    def solve(self, rho: float) -> tuple[bool, float, str]:
        """(feasible with margin, seconds, the solver's status) at the level rho; a solver
        error is the status "solver error" (counted as not feasible, and reported)."""
        self.rho.value = rho
        start = time.perf_counter()
        try:
            self.problem.solve(solver=self.solver)
        except self.cp.error.SolverError:
            return False, time.perf_counter() - start, "solver error"
        seconds = time.perf_counter() - start
        status = str(self.problem.status)
        ok = status in ("optimal", "optimal_inaccurate") and self.t.value is not None
        return bool(ok and self.t.value > MIN_GRAM_MARGIN), seconds, status

    def solution(self) -> dict:
        return {
            "grams": {key: np.array(X.value) for key, X in self.X.items()},
            "mu": np.array(self.mu.value),
            "t": float(self.t.value),
        }


def certify_lqr(
    params: RobotParams,
    controller: LQRController,
    *,
    plant: str = "paper",
    solver: str = SOS_SOLVERS[0],
    fall_angle: float = math.pi / 2,
    max_steps: int = 20,
    rel_tol: float = RHO_REL_TOL,
    sampling: dict | None = None,
    torque_limit: float | None = None,
) -> SosCertificate:
    """The largest level rho (by bisection) whose set {V <= rho} the SOS program certifies for
    the LQR ``controller`` on ``plant``, checked in exact arithmetic (:func:`verify_gram`) and
    by sampling (:func:`verify_by_sampling`, with the keyword arguments ``sampling``).

    With ``torque_limit`` (N m) the loop is T = sat(-K z): a level is certified when the
    program of each of :data:`CASES` is (the unsaturated law where |K z| <= T_max, and the
    torque T_max where -K z >= T_max, which by the mirror also covers -T_max).

    Raises
    ------
    ValueError
        For a controller with position feedback or without a Riccati P, an unknown solver or
        plant, ``max_steps`` below 1 or a torque limit that is not a positive number.
    """
    if not isinstance(controller, LQRController) or controller.P is None:
        raise ValueError("controller must be an LQRController with its Riccati P (.lqr(...))")
    if controller.include_position:
        raise ValueError("the certificate is for the LQR on (xdot, theta, thetadot), not with x")
    if solver not in SOS_SOLVERS:
        raise ValueError(f"solver must be one of {list(SOS_SOLVERS)}; got {solver!r}")
    if not (isinstance(max_steps, int) and max_steps >= 1):
        raise ValueError(f"max_steps must be an integer >= 1; got {max_steps!r}")
    get_plant(plant)
    P = _scaled_P(controller)
    eps = _eps(params, controller, P, plant)
    if not eps > 0:
        raise ValueError("the LQR's P does not decrease on the linearisation of this plant")
    if torque_limit is not None and not (math.isfinite(torque_limit) and torque_limit > 0):
        raise ValueError(f"torque_limit must be a finite number > 0 N m; got {torque_limit!r}")
    cases = CASES if torque_limit is not None else (None,)
    progs = {
        case: _Program(params, controller, plant, P, eps, solver, torque_limit, case)
        for case in cases
    }
    cap = _domain_rho(P, fall_angle)
    steps, total = 0, 0.0

    levels = []  # every level tried: how hard the bisection searched, and what it met

    def feasible(rho):
        nonlocal steps, total
        steps += 1
        row = {"rho_rad2": float(rho), "feasible": False, "status": {}}
        levels.append(row)
        for case, prog in progs.items():  # every case must be certified at this level
            ok, sec, status = prog.solve(rho)
            total += sec
            row["status"][case or "unlimited"] = status
            if not ok:
                return None
        row["feasible"] = True
        return {case: prog.solution() for case, prog in progs.items()}

    lo, hi = 0.0, cap
    best = feasible(cap)
    if best is not None:
        lo, hi = cap, None
    while hi is not None and steps < max_steps and (lo == 0.0 or hi / lo - 1.0 > rel_tol):
        mid = 0.5 * (lo + hi) if lo > 0 else hi / 4.0
        sol = feasible(mid)
        if sol is not None:
            lo, best = mid, sol
        else:
            hi = mid
    cert = SosCertificate(
        plant=plant,
        law=controller.name,
        P=P,
        rho=lo,
        degree=2,
        solver=solver,
        solve_time_s=total,
        eps=eps,
        bisection={
            "steps": steps,
            "rho_feasible": lo,
            "rho_infeasible": hi,
            "rho_domain": cap,
            "fall_angle_deg": math.degrees(fall_angle),
            "rel_tol": rel_tol,
            "gram_margin": None if best is None else min(b["t"] for b in best.values()),
            "cases": [c or "unlimited" for c in cases],
            "levels": levels,
        },
        torque_limit=torque_limit,
        multipliers=best or {},
    )
    if best is None:
        cert.gram = {"passed": False}
    else:
        checks = {c or "unlimited": verify_gram(cert.rho, best[c], progs[c]) for c in cases}
        cert.gram = {"passed": all(v["passed"] for v in checks.values()), "cases": checks}
    cert.sampling = verify_by_sampling(params, controller, cert, **(sampling or {}))
    return cert


def _rational_matrix(X: np.ndarray):
    X = 0.5 * (X + X.T)
    return [[sos.rational(v) for v in row] for row in X]


def verify_gram(rho: float, sol: dict, prog: _Program) -> dict:
    """Recompute the certificate in rationals: the multipliers' Gram matrices rounded to
    fractions must be positive definite exactly, and the main Gram matrix projected onto the
    exact identity (:func:`twr.analysis.sos.project_gram`) too. ``passed`` only when all are."""
    start = time.perf_counter()
    F = Fraction
    rho = F(rho)
    exact = {key: _rational_matrix(X) for key, X in sol["grams"].items() if key[0] != "main"}
    mu = sos.Poly(
        N_VARS, {m: sos.rational(v) for m, v in zip(prog.mu_monos, sol["mu"], strict=True)}
    )
    target = prog.fixed - mu * prog.circle
    for (name, k), G in exact.items():
        g = next(t[1] for t in prog.terms if t[0] == name)
        mult = sos.product_poly(prog.blocks[name][k], G)
        target = target + mult * (g - rho) if name == "lambda" else target - mult * g
    # The terms linear in h cannot be a sum of squares without a constant: the free
    # multiplier's constant (mu_0 h_circle = mu_0 (s^2 - 2h + h^2)) absorbs them exactly.
    # (Only without a constant in the basis: the saturated case's basis has one.)
    if prog.symmetric:
        lin = tuple(int(i == H) for i in range(N_VARS))
        target = target + F(target.terms.get(lin, 0)) / 2 * prog.circle
    checks = {f"{n}_{k}": sos.positive_definite_exact(G) for (n, k), G in exact.items()}
    basis = [m for blk in prog.blocks["main"] for m in blk]
    sizes = [len(blk) for blk in prog.blocks["main"]]
    Q = np.zeros((len(basis), len(basis)))
    positions, at = [], 0
    for k, n in enumerate(sizes):
        Q[at : at + n, at : at + n] = sol["grams"]["main", k]
        positions.append(range(at, at + n))
        at += n
    G = sos.project_gram(Q, basis, target, positions)
    checks["main"] = G is not None and all(
        sos.positive_definite_exact([[G[i][j] for j in pos] for i in pos]) for pos in positions
    )
    low, err = sos.min_eigenvalue_with_margin(G) if G is not None else (math.nan, math.nan)
    return {
        "passed": all(checks.values()),
        "checks": checks,
        "main_min_eigenvalue": low,
        "main_eigenvalue_error_bound": err,
        "main_blocks": sizes,
        "seconds": time.perf_counter() - start,
    }


def _z(states, speed_ref):
    states = np.asarray(states, dtype=float)
    return np.stack(
        [states[..., XDOT] - speed_ref, states[..., THETA], states[..., THETADOT]], axis=-1
    )


def _states(z, speed_ref):
    st = np.zeros(z.shape[:-1] + (4,))
    st[..., XDOT] = z[..., 0] + speed_ref
    st[..., THETA] = z[..., 1]
    st[..., THETADOT] = z[..., 2]
    return st


def certified_mask(cert: SosCertificate, states, speed_ref: float = 0.0) -> np.ndarray:
    """Whether each physical state (..., 4) lies in the certified set {V <= rho}."""
    return cert.V(_z(states, speed_ref)) <= cert.rho


def lyapunov_derivative(params: RobotParams, controller, cert: SosCertificate, z) -> np.ndarray:
    """dV/dt (rad^2/s) of the certificate's V along the loop at z = (xdot - xdot_ref, theta,
    thetadot), shape (..., 3), from the plant's own accelerations (not the polynomials)."""
    return _vdot(
        params, controller, cert.plant, cert.P, np.asarray(z, dtype=float), cert.torque_limit
    )


def _vdot(params, controller, plant, P, z, torque_limit=None):
    st = _states(z, 0.0)
    T = controller(st).torque
    if torque_limit is not None:
        T = np.clip(T, -torque_limit, torque_limit)
    xdd, thdd = get_plant(plant).accelerations(params, st[..., THETA], st[..., THETADOT], T)
    f = np.stack([xdd, st[..., THETADOT], thdd], axis=-1)
    return 2.0 * np.einsum("...i,ij,...j->...", z, P, f)


def verify_by_sampling(
    params: RobotParams,
    controller: LQRController,
    cert: SosCertificate,
    *,
    rho: float | None = None,
    n_dense: int = 20000,
    n_runs: int = 200,
    t_final: float = 6.0,
    dt: float = 2e-3,
    seed: int = 0,
) -> dict:
    """Check the set {V <= rho} (the certificate's level by default) by sampling: Vdot < 0 at
    ``n_dense`` random states of the set (uniform in the ellipsoid, half of them on its
    boundary), and ``n_runs`` simulations (RK4 at ``dt`` s, the numpy or C engine) from its
    boundary that all complete, in which V never rises from one integration step to the next
    (beyond rounding) and ends below its start. ``passed`` only when every check holds."""
    level = cert.rho if rho is None else float(rho)
    if not level > 0:
        return {"passed": False, "reason": "no certified level"}
    rng = np.random.default_rng(seed)
    Lc = np.linalg.cholesky(cert.P)  # P = Lc Lc'; z = sqrt(level) Lc^-T u with |u| <= 1

    def points(n, boundary):
        u = rng.standard_normal((n, 3))
        u /= np.linalg.norm(u, axis=1, keepdims=True)
        radius = np.ones(n) if boundary else rng.uniform(0, 1, n) ** (1 / 3)
        return math.sqrt(level) * np.linalg.solve(Lc.T, (u * radius[:, None]).T).T

    z = np.concatenate([points(n_dense // 2, True), points(n_dense - n_dense // 2, False)])
    vdot = _vdot(params, controller, cert.plant, cert.P, z, cert.torque_limit)
    norm2 = np.einsum("ij,ij->i", z, z)
    worst = float(np.max(vdot / np.maximum(norm2, 1e-300)))
    starts = _states(points(n_runs, True), 0.0)
    traj = simulate(
        params=params,
        controller=controller,
        initial_state=starts,
        t_final=t_final,
        dt=dt,
        record_every=1,  # V is compared at every integration step
        plant=cert.plant,
        torque_limit=cert.torque_limit,
    )
    status = np.atleast_1d(np.asarray(traj.status))
    V = cert.V(_z(traj.state, 0.0))
    rise = np.diff(V, axis=-1)
    max_rise = float(np.nanmax(rise / level))
    rise_ok = max_rise <= V_RISE_ULPS * np.finfo(float).eps
    final_ratio = float(np.nanmax(V[:, -1] / V[:, 0]))
    completed = int(np.sum(status == SimStatus.COMPLETED))
    passed = bool(worst < 0 and completed == n_runs and rise_ok and final_ratio < 1.0)
    return {
        "passed": passed,
        "rho_rad2": level,
        "n_dense": int(z.shape[0]),
        "max_vdot_over_z2": worst,
        "n_runs": n_runs,
        "runs_completed": completed,
        "max_step_rise_of_V_over_rho": max_rise,
        "max_final_over_initial_V": final_ratio,
        "t_final_s": t_final,
        "dt_s": dt,
        "seed": seed,
    }


def compare_with_roa(cert: SosCertificate, roa: RoaResult, speed: float = 0.0) -> dict:
    """The certificate against an empirical region of attraction on its (theta, thetadot) grid
    at wheel speed ``speed`` - xdot_ref (m/s): the share of the converged grid states inside
    the certified set, and the certified states that failed (which would refute it) or were
    still in transit at the horizon."""
    th, rt = np.meshgrid(np.radians(roa.theta_deg), np.radians(roa.rate_deg_s), indexing="ij")
    z = np.stack([np.full(th.shape, speed), th, rt], axis=-1)
    inside = cert.V(z) <= cert.rho
    converged = roa.outcome == Outcome.CONVERGED
    return _coverage(inside, converged, roa.outcome) | {
        "certified_tilt_deg": cert.certified_tilt_deg,
        "slice_area_deg2_s": cert.slice_area_deg2_s,
        "empirical_area_deg2_s": _empirical_area(roa),
    }


def _coverage(inside, converged, outcome) -> dict:
    n_conv = int(converged.sum())
    return {
        "certified_grid_states": int(inside.sum()),
        "converged_grid_states": n_conv,
        "certified_fraction_of_empirical": (
            float(np.sum(inside & converged) / n_conv) if n_conv else math.nan
        ),
        # A certified state that fails refutes the certificate; one in transit is slow.
        "certified_failed": int(np.sum(inside & (outcome == Outcome.FAILED))),
        "certified_in_transit": int(np.sum(inside & (outcome == Outcome.TRANSIT))),
    }


def _empirical_area(roa: RoaResult) -> float:
    """Converged share of the grid times the grid's box (deg^2/s)."""
    box = np.ptp(roa.theta_deg) * np.ptp(roa.rate_deg_s)
    return float(np.mean(roa.outcome == Outcome.CONVERGED) * box)


def lfb_rest_tilt_deg(lfb, speed_ref: float = 0.0, n: int = 20001) -> float:
    """Largest rest tilt (thetadot = 0, xdot = xdot_ref) that Omega_1 certifies, deg (on a grid
    of ``n`` pitches up to 90 deg)."""
    n = whole_number(n, "n", low=2, high=10**6)
    speed_ref = finite_real(speed_ref, "speed_ref", "m/s")
    theta = np.linspace(0.0, math.pi / 2, n)
    st = np.zeros((n, 4))
    st[:, XDOT] = speed_ref
    st[:, THETA] = theta
    inside = lfb.in_region(st, speed_ref) & lfb.in_region(-st, speed_ref)
    first_out = np.argmin(inside) if not inside.all() else n
    return math.degrees(theta[first_out - 1]) if first_out > 0 else 0.0


def lfb_compare_with_roa(roa: RoaResult) -> dict:
    """The LFB's Omega_1 (the certified mask of :func:`twr.analysis.region.empirical_roa`) against
    its empirical region, in the terms of :func:`compare_with_roa`."""
    return _coverage(roa.certified, roa.outcome == Outcome.CONVERGED, roa.outcome) | {
        "empirical_area_deg2_s": _empirical_area(roa),
    }
