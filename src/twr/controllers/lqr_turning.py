"""LQR of the turning plant on its upright linearisation (:func:`twr.plants.turning.linearise`),
tracking a speed and a yaw-rate reference.

The feedback state is z = (v - v_ref, theta, thetadot, psidot - psidot_ref) (m/s, rad, rad/s,
rad/s): the path length s and the heading psi are left out, as the planar LQR leaves out x
(the outer loop, a path tracker, owns the position). The inputs are the two motors' torques,
u = (tau_L, tau_R) = -K z (K 2 x 4, N m per unit of z), and the cost is the integral of
z' Q z + R (tau_L^2 + tau_R^2).

At the upright the linearisation splits into the reaction plant's planar block driven by T =
tau_L + tau_R and the yaw-rate integrator driven by Delta = tau_R - tau_L, and tau_L^2 + tau_R^2
= (T^2 + Delta^2)/2: with R = 2 r the LQR is the reaction plant's planar LQR of weight r on T
beside a scalar LQR of weight r on Delta (tests/test_turning_controllers.py checks it).
"""

from __future__ import annotations

import warnings

import numpy as np

from twr.controllers.base import ControlStatus
from twr.controllers.lqr import NoLqrGain, closed_loop_check
from twr.controllers.turning import TurningControlOutput, turning_output
from twr.params import RobotParams, finite_real
from twr.plants import turning
from twr.plants.turning import PSIDOT, THETA, THETADOT, V

__all__ = ["FEEDBACK", "reduced_linearisation", "lqr_gain", "LQRTurningController"]

#: The rows of the turning plant's state in the feedback state z.
FEEDBACK = (V, THETA, THETADOT, PSIDOT)


def reduced_linearisation(params: RobotParams) -> tuple[np.ndarray, np.ndarray]:
    """(A 4x4, B 4x2) of the turning plant's linearisation on (v, theta, thetadot, psidot)."""
    A, B = turning.linearise(params)
    keep = list(FEEDBACK)
    return A[np.ix_(keep, keep)], B[keep, :]


def _weights(q, r):
    q = np.asarray(q, dtype=float).reshape(-1)
    if q.shape != (4,) or not np.all(np.isfinite(q)) or np.any(q < 0):
        raise ValueError(
            f"q must be 4 finite weights >= 0 on (v - v_ref, theta, thetadot, psidot - "
            f"psidot_ref); got {np.asarray(q).tolist()}"
        )
    r = finite_real(r, "r", "1/(N m)^2 per wheel", positive=True)
    return np.diag(q), r * np.eye(2)


def lqr_gain(params: RobotParams, q, r: float):
    """(K 2x4, P 4x4, closed-loop eigenvalues 1/s) of the weights ``q`` (the diagonal of Q on
    z) and ``r`` (each wheel's torque, 1/(N m)^2); :class:`~twr.controllers.lqr.NoLqrGain`
    when the Riccati equation has no stabilising solution in double precision."""
    import control  # imported here: it costs about a second at start-up of every command

    A, B = reduced_linearisation(params)
    Q, R = _weights(q, r)
    try:
        with warnings.catch_warnings(), np.errstate(all="ignore"):
            warnings.simplefilter("ignore", RuntimeWarning)  # judged by the result below
            K, P, _ = control.lqr(A, B, Q, R)
        K, P = np.asarray(K), np.asarray(P)
        if not (np.all(np.isfinite(K)) and np.all(np.isfinite(P))):
            raise ArithmeticError("non-finite gain")
        E = closed_loop_check(A, B, K, P, Q, R)
    except (np.linalg.LinAlgError, ValueError, ArithmeticError) as exc:
        why = str(exc) if type(exc) is ArithmeticError else ""
        raise NoLqrGain([float(v) for v in np.diag(Q)], float(R[0, 0]), why) from exc
    return K, P, E


class LQRTurningController:
    """u = (tau_L, tau_R) = -K z on the turning plant's state, with z of the module.

    Parameters
    ----------
    params : RobotParams
    K : array (2, 4)
        Gain rows of tau_L and tau_R, N m per unit of z.
    P : array (4, 4), optional
        Riccati solution; :meth:`lyapunov` returns z' P z when given.
    """

    def __init__(self, params: RobotParams, K, *, P=None, name: str = "LQR (turning)"):
        params.require_turning("the turning LQR")
        K = np.asarray(K, dtype=float)
        if K.shape != (2, 4) or not np.all(np.isfinite(K)):
            raise ValueError(f"K must be 2 x 4 finite gains; got shape {K.shape}")
        self.params, self.K, self.name = params, K, name
        self.P = None if P is None else np.asarray(P, dtype=float)

    @classmethod
    def lqr(cls, params: RobotParams, q, r: float) -> LQRTurningController:
        """The LQR of Q = diag(q) on z and R = r per wheel (:func:`lqr_gain`)."""
        K, P, _ = lqr_gain(params, q, r)
        ctrl = cls(params, K, P=P)
        ctrl.q, ctrl.r = tuple(float(v) for v in np.asarray(q).reshape(-1)), float(r)
        return ctrl

    def feedback_state(self, state, speed_ref=0.0, yaw_rate_ref=0.0) -> np.ndarray:
        """z of the states (..., 4)."""
        state = np.asarray(state, dtype=float)
        v_err = state[..., V] - speed_ref
        w_err = state[..., PSIDOT] - yaw_rate_ref
        return np.stack(
            np.broadcast_arrays(v_err, state[..., THETA], state[..., THETADOT], w_err), axis=-1
        )

    def describe(self) -> dict:
        """The gain rows (N m per unit of z) and, for a designed LQR, its weights."""
        out = {"K_left": self.K[0].tolist(), "K_right": self.K[1].tolist()}
        if hasattr(self, "q"):
            out.update(q=list(self.q), r=self.r)
        return out

    def closed_loop_eigenvalues(self) -> np.ndarray:
        """Eigenvalues of A - B K on the reduced linearisation, 1/s."""
        A, B = reduced_linearisation(self.params)
        return np.linalg.eigvals(A - B @ self.K)

    def __call__(self, state, speed_ref=0.0, yaw_rate_ref=0.0) -> TurningControlOutput:
        z = self.feedback_state(state, speed_ref, yaw_rate_ref)
        with np.errstate(invalid="ignore", over="ignore"):
            u = -(z @ self.K.T)
        status = np.full(u.shape[:-1], ControlStatus.OK, dtype=np.int8)
        return turning_output(state, u[..., 0], u[..., 1], status)

    def lyapunov(self, state, speed_ref=0.0, yaw_rate_ref=0.0):
        """The cost-to-go z' P z (NaN without P)."""
        z = self.feedback_state(state, speed_ref, yaw_rate_ref)
        if self.P is None:
            return np.full(z.shape[:-1], np.nan)
        return np.einsum("...i,ij,...j->...", z, self.P, z)
