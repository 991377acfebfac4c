"""Whether fixed-step RK4 can integrate a loop at its step: the linearised closed loop's modes
against RK4's region of absolute stability, and the detection of a run that blows up.

RK4 applied to y' = lambda y multiplies y by R(z) = 1 + z + z^2/2 + z^3/6 + z^4/24 per step,
z = lambda dt. A mode that decays in the loop (Re lambda < 0) grows in the integration where
|R(z)| > 1: on the negative real axis beyond z = -2.785, on the imaginary axis beyond 2.828,
and along the boundary |R(z)| = 1 between them. Such a run diverges numerically and would end
as a "fall" that the robot does not make (issue 21: LQR weights with poles near -1840 /s give
|lambda| dt = 3.7 at dt = 2 ms). :func:`rk4_unstable_modes` tells, before a run, which members
have a decaying mode outside the region; their runs are reported as ``SimStatus.NUMERICAL``.

During a run, :class:`StiffnessMonitor` estimates the local stiffness of each step from its
own stages (Hairer and Wanner, Solving ODEs II, section IV.2: rho = |k3 - k2| / |g3 - g2|,
no extra evaluation) so that a run that leaves the stability region away from the upright
is told from a fall.

``spec`` below is a :class:`twr.sim.loop.LoopSpec` (its params, plant, controller, speed_ref,
control_period, saturate and dt).
"""

from __future__ import annotations

import numpy as np

from twr.plants.model import STATE_SIZE, XDOT, dynamics

__all__ = [
    "RK4_REAL_LIMIT",
    "rk4_amplification",
    "closed_loop_jacobian",
    "IntegrationCheck",
    "rk4_unstable_modes",
    "unstable_modes",
    "central_jacobian",
    "StiffnessMonitor",
    "stiff_steps",
    "STIFF_LIMIT",
    "STIFF_STEPS",
]

#: |z| at which RK4's stability region meets the negative real axis: R(-2.7853) = 1.
RK4_REAL_LIMIT = 2.785293563405282
#: |R(z)| above this is growth, not the rounding of |R| = 1 on the boundary.
_GROWTH = 1.0 + 1e-9
#: Relative finite-difference step of the Jacobian (central differences, error ~ h^2).
_JACOBIAN_STEP = 1e-6
#: rho dt above which a step no longer follows the mode it integrates: at z = -2 RK4 multiplies
#: by R(-2) = 1/3 where the mode decays by e^-2 = 0.135, and near the real-axis limit it
#: sustains spurious orbits (issue 21's PF case: theta' = 207 rad/s at constant theta, rho dt
#: 2.5-2.8, until the "fall").
STIFF_LIMIT = 2.0
#: Steps of a run with rho dt above STIFF_LIMIT after which its end (a fall or a non-finite
#: state) is numerical, not physical.
STIFF_STEPS = 10


def rk4_amplification(z):
    """|R(z)|, RK4's growth factor per step of the mode lambda at z = lambda dt."""
    z = np.asarray(z, dtype=complex)
    return np.abs(1.0 + z * (1.0 + z * (0.5 + z * (1.0 / 6.0 + z / 24.0))))


def closed_loop_jacobian(spec, n_members: int) -> np.ndarray:
    """d(state')/d(state) of the loop at the upright moving at the speed reference,
    (n_members, 4, 4) in 1/s: the law acting at every stage (continuous) or its torque held
    (sampled, where RK4 integrates the plant alone over a step). By central differences of
    the same dynamics and law the engines call; one matrix per member of a plant batch."""
    x0 = np.zeros((n_members, STATE_SIZE))
    x0[:, XDOT] = spec.speed_ref
    held = None
    if spec.control_period is not None:
        held = spec.saturate(spec.controller(x0, spec.speed_ref).torque)[0]

    def rates(x):
        torque = held
        if torque is None:
            torque = spec.saturate(spec.controller(x, spec.speed_ref).torque)[0]
        return dynamics(spec.params, x, torque, spec.plant)

    return central_jacobian(rates, x0)


def central_jacobian(rates, x0: np.ndarray) -> np.ndarray:
    """d rates / d state (n, m, m) at the states ``x0`` (n, m) by central differences, the
    step relative to each state component (at least 1 in its unit)."""
    n, size = x0.shape
    jac = np.empty((n, size, size))
    for j in range(size):
        h = _JACOBIAN_STEP * max(1.0, abs(x0[0, j]))
        step = np.zeros(size)
        step[j] = h
        jac[:, :, j] = (rates(x0 + step) - rates(x0 - step)) / (2.0 * h)
    return jac


class IntegrationCheck:
    """The result of :func:`rk4_unstable_modes`: per member, whether a decaying mode of the
    linearised loop lies outside RK4's region at ``dt``, and the fastest mode's |lambda| dt."""

    def __init__(self, unstable: np.ndarray, fastest: np.ndarray, dt: float) -> None:
        self.unstable = unstable
        self.fastest = fastest
        self.dt = dt

    def message(self, i: int = 0) -> str:
        """One line on member ``i``: what failed and what to do."""
        return (
            f"unstable integration: the linearised loop's fastest mode has |lambda| dt = "
            f"{self.fastest[i]:.3g} at dt = {self.dt:g} s, outside RK4's stability region "
            f"({RK4_REAL_LIMIT:.4g} on the real axis): give dt <= "
            f"{self.largest_stable_dt(i):.3g} s or method='reference'"
        )

    def largest_stable_dt(self, i: int = 0) -> float:
        """A step (s) that puts the fastest mode of member ``i`` on the real-axis limit."""
        return 0.9 * RK4_REAL_LIMIT * self.dt / self.fastest[i]


def rk4_unstable_modes(spec, n_members: int) -> IntegrationCheck:
    """Which members' linearised loops RK4 cannot integrate at ``spec.dt`` (see the module)."""
    with np.errstate(all="ignore"):  # gains beyond double precision give no linearisation
        jac = closed_loop_jacobian(spec, n_members)
    return unstable_modes(jac, spec.dt)


def unstable_modes(jacobians: np.ndarray, dt: float) -> IntegrationCheck:
    """Which of the closed-loop Jacobians (n_members, m, m) (1/s, of any loop) have a decaying
    mode outside RK4's stability region at the step ``dt`` (s)."""
    n_members, size = jacobians.shape[0], jacobians.shape[1]
    jac = jacobians.reshape(n_members, size * size)
    # a member whose linearisation is not finite is run as it is (its run says what happens)
    jac = np.where(np.isfinite(jac).all(axis=1)[:, None], jac, np.nan)
    # members that share a plant and a law share a matrix: one eigenvalue problem each
    unique, index = np.unique(jac, axis=0, return_inverse=True)
    lam = np.full((unique.shape[0], size), np.nan, dtype=complex)
    ok = np.isfinite(unique).all(axis=1)
    with np.errstate(all="ignore"):
        lam[ok] = np.linalg.eigvals(unique[ok].reshape(-1, size, size))
    lam = lam[index.reshape(-1)]
    finite = np.isfinite(lam).all(axis=1)
    lam = np.where(np.isfinite(lam), lam, 0.0)
    decaying = lam.real < 0.0
    with np.errstate(over="ignore", invalid="ignore"):  # |lambda dt| near 1e308: inf grows
        grows = rk4_amplification(lam * dt) > _GROWTH
    unstable = finite & np.any(decaying & grows, axis=1)
    fastest = np.max(np.abs(lam), axis=1) * dt
    return IntegrationCheck(unstable, fastest, dt)


def stiff_steps(x, k1, k2, k3, dt: float) -> np.ndarray:
    """Whether each RK4 step (states and stage slopes (..., 4)) has rho dt above
    :data:`STIFF_LIMIT`, rho = |k3 - k2| / (dt/2 |k2 - k1|); a non-finite stage counts."""
    with np.errstate(all="ignore"):
        num = np.linalg.norm(k3 - k2, axis=-1)
        den = 0.5 * dt * np.linalg.norm(k2 - k1, axis=-1)
        # a difference of stages at the rounding of the state says nothing
        scale = np.linalg.norm(x, axis=-1) + dt * np.linalg.norm(k1, axis=-1)
        floor = 1e3 * np.finfo(float).eps * scale
        stiff = (num * dt > STIFF_LIMIT * den) & (den > floor)
    return stiff | ~np.isfinite(num)


class StiffnessMonitor:
    """Counts, per member, the RK4 steps whose own stages put the local stiffness beyond
    :data:`STIFF_LIMIT`: rho dt with rho = |k3 - k2| / |g3 - g2| and g3 - g2 = dt/2 (k2 - k1).
    A member that ends (a fall or a non-finite state) after :data:`STIFF_STEPS` such steps
    ended numerically."""

    def __init__(self, n_members: int, dt: float) -> None:
        self.dt = dt
        self.count = np.zeros(n_members, dtype=np.int64)

    def step(self, x: np.ndarray, k1: np.ndarray, k2: np.ndarray, k3: np.ndarray) -> None:
        """Update the counts from one step's state and first three stage slopes (N, 4)."""
        self.count += stiff_steps(x, k1, k2, k3, self.dt)

    def numerical(self) -> np.ndarray:
        """Members whose run had :data:`STIFF_STEPS` steps beyond the limit (N,) bool."""
        return self.count >= STIFF_STEPS
