"""Nonlinear MPC: multiple shooting on the plant's own nonlinear dynamics, solved by IPOPT
through CasADi (Andersson, Gillis, Horn, Rawlings and Diehl, CasADi, Math. Prog. Comp. 11,
2019; Wachter and Biegler, Math. Prog. 106, 2006), warm-started from the previous sample's
solution shifted by one step.

Problem at each sample, z = (xdot - xdot_ref, theta, thetadot) (the dynamics depend on
neither x nor a constant speed reference), the torque held over each control period h (the
engines' zero-order hold)::

    minimise  sum_{k<N} (z_k' Q z_k + R T_k^2) + z_N' P z_N
    subject to z_0 = the measured state,  z_{k+1} = F(z_k, T_k),  |T_k| <= T_max

with F one period of RK4 (``substeps`` steps) on eqs. 1-2 with the
plant's body torque -eps T (:func:`twr.plants.paper.solve`: eps = 0 on the paper's plant, 1 on
the reaction plant) and P the terminal cost of the linear MPC (the DARE of the discretised
linearisation, :mod:`.mpc_linear`). Every solve's wall time is kept.
"""

from __future__ import annotations

import warnings

import casadi
import numpy as np

from twr.controllers.lqr import reduced_linearisation
from twr.controllers.mpc_linear import discretise, terminal_cost
from twr.controllers.receding_horizon import RecedingHorizon, check_horizon
from twr.controllers.sampled import DEFAULT_CONTROL_PERIOD
from twr.params import RobotParams
from twr.plants import Plant
from twr.plants.paper import solve

__all__ = ["NonlinearMPCController", "design_nonlinear_mpc", "DEFAULT_NMPC_HORIZON"]

#: Steps of the horizon (0.05 s at 200 Hz): short, so that IPOPT's solve fits a sample.
DEFAULT_NMPC_HORIZON = 10
#: IPOPT's options: silent, its tolerance, an iteration cap that bounds a solve's time.
IPOPT_OPTIONS = {
    "ipopt.print_level": 0,
    "ipopt.sb": "yes",
    "ipopt.tol": 1e-8,
    "ipopt.max_iter": 100,
    "print_time": False,
}

REFERENCE = (
    "Andersson et al., CasADi, Math. Prog. Comp. 11 (2019) 1-36; Wachter and Biegler, IPOPT, "
    "Math. Prog. 106 (2006) 25-57; multiple shooting: Bock and Plitt, IFAC World Congress 1984; "
    "Rawlings, Mayne and Diehl, Model Predictive Control (2017)"
)


def _rates(params: RobotParams, eps: float, z, torque):
    """d(xdot - xdot_ref, theta, thetadot)/dt of eqs. 1-2 with the body torque -eps T, on
    CasADi values (a constant speed reference leaves the accelerations as they are)."""
    with warnings.catch_warnings():
        # paper.solve calls np.sin on a CasADi symbol, which CasADi maps to its own sin and
        # announces once; the expression is the plant's own
        warnings.simplefilter("ignore", FutureWarning)
        xddot, thetaddot = solve(params, z[1], z[2], torque, -eps * torque)
    return casadi.vertcat(xddot, z[2], thetaddot)


class NonlinearMPCController(RecedingHorizon):
    """The nonlinear MPC as a sampled controller (one NLP per member and call: it runs at
    ``control_period`` and is ``reset()`` before each run, :mod:`.sampled`).

    Parameters
    ----------
    params : RobotParams
    q, r : the weights of :class:`twr.controllers.mpc_linear.LinearMPCController` on
        (xdot - xdot_ref, theta, thetadot) and T.
    plant : Plant or str
        A plant of the form of eqs. 1-2 with a body torque (``body_reaction``).
    horizon : int
    period : float
        Control period, s.
    torque_limit : float or None
        N m.
    substeps : int
        RK4 steps per period in the prediction.
    """

    law = "nonlinear MPC, multiple shooting, IPOPT (CasADi), first move applied"
    rule = (
        "the plant's eqs. 1-2 (body torque -eps T) by RK4 over each held period, stage cost "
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
        horizon: int = DEFAULT_NMPC_HORIZON,
        period: float = DEFAULT_CONTROL_PERIOD,
        torque_limit: float | None = None,
        substeps: int = 2,
    ) -> None:
        super().__init__(
            params, q, r, plant=plant, horizon=check_horizon(horizon, "horizon", 100),
            period=period, torque_limit=torque_limit,
        )  # fmt: skip
        self.substeps = check_horizon(substeps, "substeps", 20)
        self.plant.require("body_reaction", "the nonlinear MPC")
        A, B = reduced_linearisation(params, False, self.plant)
        self.P, _ = terminal_cost(*discretise(A, B, self.control_period), self.Q, self.R)
        self._build()
        self.start_memory(self._n_w)
        self.name = "nonlinear MPC"

    def _build(self) -> None:
        N, h = self.horizon, self.control_period / self.substeps
        z, torque = casadi.SX.sym("z", 3), casadi.SX.sym("T")
        eps = float(self.plant.body_reaction)

        def f(zz):
            return _rates(self.params, eps, zz, torque)

        step = z
        for _ in range(self.substeps):  # RK4 of one period, the torque held
            k1 = f(step)
            k2 = f(step + 0.5 * h * k1)
            k3 = f(step + 0.5 * h * k2)
            k4 = f(step + h * k3)
            step = step + (h / 6.0) * (k1 + 2 * k2 + 2 * k3 + k4)
        period_map = casadi.Function("F", [z, torque], [step])
        Z = casadi.SX.sym("Z", 3, N + 1)
        U = casadi.SX.sym("U", N)
        p = casadi.SX.sym("p", 3)  # the measured z_0
        Q, P, R = casadi.DM(self.Q), casadi.DM(self.P), float(self.R[0, 0])
        cost, gaps = 0, [Z[:, 0] - p]
        for k in range(N):
            cost += casadi.mtimes([Z[:, k].T, Q, Z[:, k]]) + R * U[k] ** 2
            gaps.append(Z[:, k + 1] - period_map(Z[:, k], U[k]))
        cost += casadi.mtimes([Z[:, N].T, P, Z[:, N]])
        w = casadi.vertcat(casadi.reshape(Z, -1, 1), U)
        self._n_w = int(w.shape[0])
        nlp = {"x": w, "f": cost, "g": casadi.vertcat(*gaps), "p": p}
        self.solver = casadi.nlpsol("nmpc", "ipopt", nlp, IPOPT_OPTIONS)
        bound = np.inf if self.torque_limit is None else self.torque_limit
        self._lbx = np.concatenate([np.full(3 * (N + 1), -np.inf), np.full(N, -bound)])
        self._ubx = -self._lbx
        self._n_g = 3 * (N + 1)

    def _solve(self, z0, guess):
        result = self.solver(
            x0=guess, p=z0, lbx=self._lbx, ubx=self._ubx,
            lbg=np.zeros(self._n_g), ubg=np.zeros(self._n_g),
        )  # fmt: skip
        return np.asarray(result["x"]).reshape(-1), bool(self.solver.stats()["success"])

    def solve(self, z0: np.ndarray, guess: np.ndarray):
        """(the optimal w: states z_0..z_N then moves, whether IPOPT succeeded) from z0 =
        (xdot - xdot_ref, theta, thetadot); the wall time joins :attr:`solve_times`."""
        return self.timed(self._solve, z0, guess)

    def _shifted(self, w: np.ndarray, z0: np.ndarray) -> np.ndarray:
        """The previous plan one step on: states and moves shifted, the last repeated, the
        first state the measured one."""
        N = self.horizon
        Z = w[: 3 * (N + 1)].reshape(N + 1, 3)
        U = w[3 * (N + 1) :]
        Z = np.vstack([z0, Z[2:], Z[-1:]])
        return np.concatenate([Z.reshape(-1), U[1:], U[-1:]])

    def _plan(self, z0, speed_ref, previous):
        w, solved = self.solve(z0, self._shifted(previous, z0))
        return w[3 * (self.horizon + 1)], w, solved

    def describe(self) -> dict:
        """The rule, its reference, the weights, horizon, substeps, limit and solve times."""
        return {**super().describe(), "substeps": self.substeps}


def design_nonlinear_mpc(params: RobotParams, plant: str | Plant = "paper", *, q, r, **options):
    """The nonlinear-MPC entrant (options: those of :class:`NonlinearMPCController`)."""
    return NonlinearMPCController(params, q, r, plant=plant, **options)
