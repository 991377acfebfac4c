"""Linear MPC with the torque limit as a constraint: a condensed QP on the upright
linearisation discretised at the control rate, solved by OSQP (Stellato, Banjac, Goulart,
Bemporad and Boyd, OSQP: an operator splitting solver for quadratic programs, Math. Prog.
Comp. 12, 2020), warm-started from the previous sample's solution shifted by one step.

Problem at each sample, z the feedback state of :func:`twr.controllers.lqr.reduced_linearisation`
(default (xdot - xdot_ref, theta, thetadot)), zero-order hold over the period h::

    minimise  sum_{k<N} (z_k' Q z_k + R T_k^2) + z_N' P z_N
    subject to z_{k+1} = Ad z_k + Bd T_k,  |T_k| <= T_max

with P the solution of the discrete algebraic Riccati equation of (Ad, Bd, Q, R)
(scipy.linalg.solve_discrete_are), so that without an active limit the first move is the
discrete LQR's (-K_dlqr z_0) for every horizon. Condensed: z_k = Ad^k z_0 + sum Ad^(k-1-j) Bd
T_j eliminates the states, leaving N variables, the Hessian H = 2 (G' Qbar G + Rbar) fixed and
the linear term 2 G' Qbar Phi z_0 updated each sample (Maciejowski, Predictive Control with
Constraints, 2002, ch. 3). The first move is applied (receding horizon). Every solve's wall
time is kept (:meth:`LinearMPCController.solve_timing`).
"""

from __future__ import annotations

import numpy as np
import osqp
import scipy.linalg
import scipy.sparse

from twr.controllers.lqr import reduced_linearisation
from twr.controllers.receding_horizon import RecedingHorizon
from twr.controllers.sampled import DEFAULT_CONTROL_PERIOD
from twr.params import RobotParams
from twr.plants import Plant

__all__ = [
    "discretise",
    "terminal_cost",
    "condensed_qp",
    "LinearMPCController",
    "design_linear_mpc",
    "DEFAULT_HORIZON",
]

#: Steps of the horizon (0.1 s at 200 Hz): with the Riccati terminal cost a short horizon
#: loses only what the limit changes within it.
DEFAULT_HORIZON = 20
#: OSQP's tolerances and iteration cap (no polishing: OSQP prints a line at every polish).
OSQP_SETTINGS = dict(
    eps_abs=1e-8, eps_rel=1e-8, max_iter=4000, polishing=False, verbose=False, warm_starting=True
)

REFERENCE = (
    "Stellato et al., OSQP, Math. Prog. Comp. 12 (2020) 637-672; Maciejowski, Predictive "
    "Control with Constraints (2002), ch. 3 (condensed QP); terminal cost from the DARE: "
    "Rawlings, Mayne and Diehl, Model Predictive Control (2017), ch. 2"
)


def discretise(A: np.ndarray, B: np.ndarray, period: float):
    """(Ad, Bd) of x' = A x + B u under a zero-order hold of ``period`` (s)."""
    n, m = B.shape
    block = np.zeros((n + m, n + m))
    block[:n, :n], block[:n, n:] = A, B
    expm = scipy.linalg.expm(block * period)
    return expm[:n, :n], expm[:n, n:]


def terminal_cost(Ad, Bd, Q, R):
    """(P, K): the DARE's solution and the discrete LQR gain K = (R + Bd'P Bd)^-1 Bd'P Ad."""
    P = scipy.linalg.solve_discrete_are(Ad, Bd, Q, R)
    K = np.linalg.solve(R + Bd.T @ P @ Bd, Bd.T @ P @ Ad)
    return P, K


def condensed_qp(Ad, Bd, Q, R, P, horizon: int):
    """(H, F): the cost is 1/2 U' H U + (F z_0)' U + const in the moves U (N,)."""
    n = Ad.shape[0]
    powers = [np.eye(n)]
    for _ in range(horizon):
        powers.append(Ad @ powers[-1])
    G = np.zeros((horizon * n, horizon))  # z_1..z_N from U
    for k in range(1, horizon + 1):
        for j in range(k):
            G[(k - 1) * n : k * n, j] = (powers[k - 1 - j] @ Bd)[:, 0]
    Phi = np.vstack(powers[1:])
    Qbar = scipy.linalg.block_diag(*([Q] * (horizon - 1) + [P]))
    Rbar = np.eye(horizon) * float(np.asarray(R).reshape(-1)[0])
    H = 2.0 * (G.T @ Qbar @ G + Rbar)
    F = 2.0 * G.T @ Qbar @ Phi
    return 0.5 * (H + H.T), F


class LinearMPCController(RecedingHorizon):
    """The linear MPC as a sampled controller (one QP per member and call: it runs at
    ``control_period`` and is ``reset()`` before each run, :mod:`.sampled`).

    Parameters
    ----------
    params : RobotParams
    q : sequence or array
        Diagonal of Q (or Q) in the units of z.
    r : float
        Weight of the torque, 1/(N m)^2.
    plant : Plant or str
    horizon : int
        Steps N.
    period : float
        Control period h, s.
    torque_limit : float or None
        |T| <= torque_limit (N m) on every move; None for none.
    include_position : bool
        z includes x (speed reference 0 only).
    """

    law = "linear MPC, condensed QP (OSQP), first move applied"
    rule = (
        "the upright linearisation under a zero-order hold at the control period, stage cost "
        "z'Qz + R T^2, terminal cost from the DARE, |T| <= the limit"
    )
    reference = REFERENCE

    def __init__(
        self,
        params: RobotParams,
        q,
        r: float,
        *,
        plant: str | Plant = "paper",
        horizon: int = DEFAULT_HORIZON,
        period: float = DEFAULT_CONTROL_PERIOD,
        torque_limit: float | None = None,
        include_position: bool = False,
    ) -> None:
        super().__init__(
            params, q, r, plant=plant, horizon=horizon, period=period,
            torque_limit=torque_limit, include_position=include_position,
        )  # fmt: skip
        A, B = reduced_linearisation(params, self.include_position, self.plant)
        self.Ad, self.Bd = discretise(A, B, self.control_period)
        self.P, self.K_dlqr = terminal_cost(self.Ad, self.Bd, self.Q, self.R)
        self.H, self.F = condensed_qp(self.Ad, self.Bd, self.Q, self.R, self.P, self.horizon)
        bound = np.inf if self.torque_limit is None else self.torque_limit
        self.solver = osqp.OSQP()
        self.solver.setup(
            P=scipy.sparse.csc_matrix(np.triu(self.H)),
            q=np.zeros(self.horizon),
            A=scipy.sparse.identity(self.horizon, format="csc"),
            l=np.full(self.horizon, -bound),
            u=np.full(self.horizon, bound),
            **OSQP_SETTINGS,
        )
        self.start_memory(self.horizon)
        self.name = "linear MPC"

    def _solve(self, z0: np.ndarray, warm: np.ndarray | None):
        self.solver.update(q=self.F @ z0)
        if warm is not None:
            self.solver.warm_start(x=warm)
        result = self.solver.solve(raise_error=False)  # a failed solve is counted, not raised
        solved = result.info.status in ("solved", "solved inaccurate")
        return np.asarray(result.x, dtype=float), solved

    def solve(self, z0: np.ndarray, warm: np.ndarray | None = None) -> tuple[np.ndarray, bool]:
        """The optimal moves U (N,) from z0 (n,) and whether OSQP reports them solved; the
        wall time joins :attr:`solve_times`."""
        return self.timed(self._solve, z0, warm)

    def _plan(self, z0, speed_ref, previous):
        # the previous plan shifted by one step, its last move repeated
        moves, solved = self.solve(z0, np.concatenate([previous[1:], previous[-1:]]))
        return moves[0], moves, solved


def design_linear_mpc(params: RobotParams, plant: str | Plant = "paper", *, q, r, **options):
    """The linear-MPC entrant (options: those of :class:`LinearMPCController`)."""
    return LinearMPCController(params, q, r, plant=plant, **options)
