"""Linear state feedback on the upright linearisation: LQR (python-control's Riccati solver)
and pole placement for a given closed-loop polynomial (Ackermann's formula).

The feedback state is z = (xdot - xdot_ref, theta, thetadot) (m/s, rad, rad/s), or with
``include_position`` z = (x, xdot - xdot_ref, theta, thetadot) (then only zero speed
references are allowed, since the law regulates x to 0). The torque is T = -K z, N m.
The linearisation is that of the plant named by ``plant`` (:mod:`twr.plants`): the paper's
by default, or the reaction plant's.
"""

from __future__ import annotations

import warnings

import numpy as np

from twr.controllers.base import ControlOutput, ControlStatus, nonfinite_guard
from twr.params import RobotParams, finite_real, real_array
from twr.plants import PAPER, Plant, get_plant
from twr.plants.model import THETA, THETADOT, XDOT, X, linearise

__all__ = [
    "LQRController",
    "NoLqrGain",
    "reduced_linearisation",
    "lqr_gain",
    "gain_for_polynomial",
]


def reduced_linearisation(
    params: RobotParams, include_position: bool = False, plant: str | Plant = "paper"
):
    """(A, B) of the plant's linearisation on the feedback state (with or without x)."""
    A, B = linearise(params, plant)
    keep = [X, XDOT, THETA, THETADOT] if include_position else [XDOT, THETA, THETADOT]
    return A[np.ix_(keep, keep)], B[keep, :]


def _weights(q, r, n):
    q = np.atleast_1d(real_array(q, "q (the state weights Q)", finite=False))
    Q = np.diag(q) if q.ndim == 1 else q
    if Q.shape != (n, n):
        raise ValueError(f"Q must have {n} diagonal entries or be {n}x{n} (q); got shape {q.shape}")
    if not np.all(np.isfinite(Q)) or np.any(np.linalg.eigvalsh(Q / 2 + Q.T / 2) < 0):
        raise ValueError("Q must be finite, symmetric and positive semidefinite (q)")
    R = finite_real(r, "R", "(1/(N m)^2)", positive=True)
    return Q, np.array([[R]])


def lqr_gain(
    params: RobotParams, q, r, include_position: bool = False, plant: str | Plant = "paper"
):
    """LQR gain K (1 x n), Riccati solution P and closed-loop eigenvalues.

    Minimises the integral of z' Q z + R T^2 on the linearisation. ``q`` is the diagonal of
    Q (or the full matrix) in the units of z, ``r`` weights torque in 1/(N m)^2.
    """
    import control  # imported here: it costs about a second at start-up of every command

    A, B = reduced_linearisation(params, include_position, plant)
    Q, R = _weights(q, r, A.shape[0])
    try:
        with warnings.catch_warnings(), np.errstate(all="ignore"):
            warnings.simplefilter("ignore", RuntimeWarning)  # judged by the result below
            K, P, E = control.lqr(A, B, Q, R)
        if not (np.all(np.isfinite(K)) and np.all(np.isfinite(P))):
            raise ArithmeticError("non-finite gain")
        K, P = np.asarray(K), np.asarray(P)
        E = closed_loop_check(A, B, K, P, Q, R)
    except (np.linalg.LinAlgError, ValueError, ArithmeticError) as exc:
        why = str(exc) if type(exc) is ArithmeticError else ""  # ours, not a library's words
        raise NoLqrGain([float(v) for v in np.diag(Q)], float(R[0, 0]), why) from exc
    return K, P, E


#: Largest relative Riccati residual ||A'P + PA - PBR^-1B'P + Q|| / (sum of the terms' norms)
#: of a gain accepted as the LQR solution: the residual of a solved equation grows with the
#: spread of the weights (measured 1e-15 at q/r = 1e4, up to 2e-2 at 1e14 on the robot
#: presets), a P that overflowed or solves another equation leaves order 1.
RICCATI_RESIDUAL = 0.1
#: Largest closed-loop real part accepted, relative to the fastest eigenvalue (at least
#: 1 1/s): an eigenvalue at 0 within rounding is a mode the weights leave unregulated
#: (q = 0), not an unstable one.
MARGINAL = 1e-9


def closed_loop_check(A, B, K, P, Q, R) -> np.ndarray:
    """The eigenvalues of A - B K (1/s) after checking that K is a stabilising solution of
    the Riccati equation of Q and R (P its solution): every eigenvalue finite with a real
    part <= 0 (within :data:`MARGINAL`), and the relative residual below
    :data:`RICCATI_RESIDUAL`.

    Raises
    ------
    ArithmeticError
        When the closed loop is unstable or not finite, or P does not solve the equation.
    """
    with np.errstate(all="ignore"):
        E = np.linalg.eigvals(A - B @ K)
        if not np.all(np.isfinite(E)):
            raise ArithmeticError("the closed loop's eigenvalues are not finite")
        worst = float(np.max(E.real))
        if worst > MARGINAL * max(1.0, float(np.max(np.abs(E)))):
            raise ArithmeticError(f"the closed loop has an eigenvalue at {worst:+.3g} 1/s")
        gain_term = P @ B @ np.linalg.solve(R, B.T) @ P
        terms = (A.T @ P, P @ A, gain_term, Q)
        residual = np.linalg.norm(A.T @ P + P @ A - gain_term + Q)
        scale = sum(np.linalg.norm(t) for t in terms)
        if not (
            np.isfinite(residual) and np.isfinite(scale) and residual <= RICCATI_RESIDUAL * scale
        ):
            raise ArithmeticError("the Riccati solution does not solve the equation")
    return E


class NoLqrGain(ValueError):
    """The Riccati equation of the weights ``q`` (diagonal) and ``r`` could not be solved."""

    REASON = (
        "give no stabilising gain that can be computed: weights this far apart (r/q beyond "
        "about 1e-16 or 1e16) leave the Riccati equation unsolvable in double precision"
    )

    def __init__(self, q: list[float], r: float, why: str = "") -> None:
        self.q, self.r = q, r
        self.why = f" ({why})" if why else ""
        super().__init__(f"the LQR weights q = {q} and r = {r:g} {self.REASON}{self.why}")


def gain_for_polynomial(params: RobotParams, coefficients, include_position: bool = False):
    """Gain K whose closed loop A - B K has the given characteristic polynomial.

    ``coefficients`` are highest power first, in physical time (per second), of degree n
    (3 without position, 4 with); the leading coefficient is normalised away.
    """
    A, B = reduced_linearisation(params, include_position)
    coefficients = real_array(coefficients, "coefficients")
    if coefficients.shape != (A.shape[0] + 1,) or coefficients[0] == 0:
        raise ValueError(f"need {A.shape[0] + 1} polynomial coefficients with a nonzero lead")
    with np.errstate(all="ignore"):
        poles = np.roots(coefficients / coefficients[0])
    if not np.all(np.isfinite(poles)):
        raise ValueError(f"the polynomial {coefficients.tolist()} has no finite roots")
    import control

    with np.errstate(all="ignore"):
        K = np.asarray(control.acker(A, B, poles)).reshape(1, -1)
        E = np.linalg.eigvals(A - B @ K) if np.all(np.isfinite(K)) else np.array([np.nan])
    if np.all(poles.real < 0) and not (np.all(np.isfinite(E)) and np.all(E.real < 0)):
        raise ValueError(
            f"the polynomial {coefficients.tolist()} has stable roots but the placed gain "
            f"{K.ravel().tolist()} does not stabilise the linearisation (closed-loop "
            f"eigenvalues {np.round(E, 6).tolist()} 1/s): the poles are beyond what double "
            "precision places"
        )
    return K


class LQRController:
    """Linear state feedback T = -K z on the physical state.

    Parameters
    ----------
    params : RobotParams
    K : array (n,)
        Gain on z, N m per unit of each z component.
    include_position : bool
        Whether z includes x (then the speed reference must be 0).
    P : array (n, n), optional
        Riccati solution; :meth:`lyapunov` returns z' P z when given.
    plant : Plant or str
        The plant whose linearisation K was designed on (for the eigenvalues and reports);
        the controller holds the :class:`~twr.plants.Plant`.
    """

    def __init__(
        self,
        params: RobotParams,
        K,
        *,
        include_position: bool = False,
        P=None,
        name="LQR",
        plant: str | Plant = "paper",
    ):
        K = real_array(K, "K", finite=False).reshape(-1)
        n = 4 if include_position else 3
        if K.shape != (n,) or not np.all(np.isfinite(K)):
            raise ValueError(f"K must hold {n} finite gains; got {K!r}")
        self.params = params
        self.K = K
        self.include_position = include_position
        self.P = None if P is None else np.asarray(P, dtype=float)
        self.name = name
        self.plant = get_plant(plant)

    @classmethod
    def lqr(
        cls,
        params: RobotParams,
        q=(1.0, 100.0, 1.0),
        r: float = 1e-2,
        *,
        include_position: bool = False,
        plant: str | Plant = "paper",
    ) -> LQRController:
        """LQR on the linearisation of ``plant`` with Q = diag(q) (units of z) and R = r
        (1/(N m)^2)."""
        K, P, _ = lqr_gain(params, q, r, include_position, plant)
        plant = get_plant(plant)
        name = "LQR" if plant is PAPER else f"LQR ({plant.name})"  # the paper's is the default
        ctrl = cls(params, K, include_position=include_position, P=P, name=name, plant=plant)
        ctrl.q, ctrl.r = tuple(np.atleast_1d(q)), float(r)
        return ctrl

    @classmethod
    def from_polynomial(cls, params: RobotParams, coefficients, *, include_position=False):
        """Pole placement: the closed loop has the given characteristic polynomial."""
        K = gain_for_polynomial(params, coefficients, include_position)
        return cls(params, K, include_position=include_position, name="linear (placed)")

    def feedback_state(self, state, speed_ref: float = 0.0) -> np.ndarray:
        """z of the physical states, shape (..., n)."""
        state = np.asarray(state, dtype=float)
        cols = [state[..., XDOT] - speed_ref, state[..., THETA], state[..., THETADOT]]
        if self.include_position:
            if speed_ref != 0.0:
                raise ValueError("an LQR with position feedback needs speed_ref = 0 m/s")
            cols.insert(0, state[..., X])
        return np.stack(cols, axis=-1)

    def describe(self) -> dict:
        """The gain row K (N m per unit of z), for reports and JSON."""
        return {"K": [float(k) for k in self.K]}

    def closed_loop_eigenvalues(self) -> np.ndarray:
        """Eigenvalues of A - B K on the linearisation of the design's plant, 1/s."""
        A, B = reduced_linearisation(self.params, self.include_position, self.plant)
        return np.linalg.eigvals(A - B @ self.K.reshape(1, -1))

    def __call__(self, state, speed_ref: float = 0.0) -> ControlOutput:
        z = self.feedback_state(state, speed_ref)
        with np.errstate(invalid="ignore", over="ignore"):
            torque = -(z @ self.K)
        status = np.full(torque.shape, ControlStatus.OK, dtype=np.int8)
        torque, status = nonfinite_guard(np.asarray(state, dtype=float), torque, status)
        return ControlOutput(torque=torque, status=status.astype(np.int8))

    def lyapunov(self, state, speed_ref: float = 0.0):
        """Cost-to-go z' P z of the LQR (NaN for a placed gain without P)."""
        z = self.feedback_state(state, speed_ref)
        if self.P is None:
            return np.full(z.shape[:-1], np.nan)
        return np.einsum("...i,ij,...j->...", z, self.P, z)
