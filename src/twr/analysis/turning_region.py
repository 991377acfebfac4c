"""The turning LFB law's certificate measured by simulation (docs/turning.md, section 8): from
starts on the boundary of the planar law's certified set Omega_1 = {V1 < K} (the reaction law's
V1 of (v, theta, thetadot)), the robot turns on the spot at a constant yaw rate W; does the
trajectory stay in that planar set (is it invariant at W), in the certified tilt, and does
it converge?

The runs start with psidot = W and track (v, psidot) = (0, W): the case the certificate at a
constant yaw rate speaks of, without lift-off (on the spot the centre of mass moves on no
circle). Each run is recorded at every integration step, so the largest V1/K is that of every
step.
"""

from __future__ import annotations

import math

import numpy as np

from twr.controllers.lfb_turning import LFBTurningController
from twr.plants.turning import FULL_STATE_SIZE, PSIDOT, THETA, THETADOT, V
from twr.sim.references import ConstantReference
from twr.sim.turning import simulate_turning
from twr.sim.turning_loop import TurningLoop, TurningStatus

__all__ = [
    "CONVERGED_PITCH_DEG",
    "planar_boundary_starts",
    "invariance_at",
    "invariance_table",
    "largest_invariant_rate",
]

#: A run has converged when it completes its horizon with |theta| below this, degrees.
CONVERGED_PITCH_DEG = 2.0


def planar_boundary_starts(controller: LFBTurningController, n: int = 8, fraction: float = 0.999):
    """``n`` full states (n, 8) at rest in yaw on the level V1 = ``fraction`` K of the planar
    certified set: along the directions of a circle in the (theta, theta') plane tilted
    towards the speed error (a unit of each normalised coordinate), each scaled to the first
    point where V1 reaches the level (bisection) inside the certified tilt."""
    p, level = controller.params, fraction * controller.planar.omega1_level()
    starts = np.zeros((n, FULL_STATE_SIZE))
    for i, angle in enumerate(np.linspace(0.0, 2.0 * math.pi, n, endpoint=False)):
        # normalised (q', theta, theta') direction: mostly pitch and pitch rate, some speed
        direction = np.array([0.3 * math.sin(2.0 * angle), math.cos(angle), math.sin(angle)])
        scale = np.array([p.speed_scale, 1.0, 1.0 / p.time_scale])

        def value(radius, direction=direction, scale=scale):
            x = np.zeros(FULL_STATE_SIZE)
            x[[V, THETA, THETADOT]] = radius * direction * scale
            inside = abs(x[THETA]) < controller.certified_tilt
            return controller.planar_lyapunov(x) if inside else np.inf

        low, high = 0.0, 0.05
        while value(high) < level:
            low, high = high, 2.0 * high
        for _ in range(60):
            mid = 0.5 * (low + high)
            low, high = (mid, high) if value(mid) < level else (low, mid)
        starts[i, [V, THETA, THETADOT]] = low * direction * scale
    return starts


def invariance_at(
    controller: LFBTurningController,
    yaw_rate: float,
    starts: np.ndarray,
    *,
    t_final: float = 6.0,
    dt: float = 2e-3,
    method: str = "reference",
) -> dict:
    """The runs from ``starts`` (N, 8) turning on the spot at ``yaw_rate`` (rad/s): the largest
    planar V1 / K over every step of every run (above 1: the planar set is left), the largest
    rise of the law's own V1 at that yaw rate (the certificate: <= 0 up to the integration
    error), the largest |theta| / certified tilt, whether every run converged and whether
    every wheel stayed on the floor (the runs go on when one does not: the certificate is that
    of eqs. T1-T3)."""
    starts = np.array(starts, dtype=float)
    starts[:, PSIDOT] = yaw_rate
    spec = TurningLoop(
        params=controller.params,
        controller=controller,
        t_final=t_final,
        dt=dt,
        reference=ConstantReference(0.0, yaw_rate),
        end_at_contact_loss=False,  # the certificate speaks of eqs. T1-T3, whatever the floor
    )
    traj = simulate_turning(spec, starts, method=method)
    level = controller.planar.omega1_level()
    with np.errstate(invalid="ignore"):
        planar = np.nanmax(controller.planar_lyapunov(traj.state, 0.0)) / level
    final = np.array([np.degrees(abs(traj[i].until_end().theta[-1])) for i in range(len(starts))])
    converged = (np.asarray(traj.status) == TurningStatus.COMPLETED) & (final < CONVERGED_PITCH_DEG)
    return {
        "yaw_rate_rad_s": float(yaw_rate),
        "max_planar_level_ratio": float(planar),
        "max_turning_v1_rise": float(np.nanmax(traj.metrics["lyapunov_max_rise"])),
        "max_tilt_ratio": float(np.nanmax(np.abs(traj.theta)) / controller.certified_tilt),
        "all_converged": bool(np.all(converged)),
        "wheels_stayed_down": bool(np.all(np.isnan(traj.metrics["liftoff_time_s"]))),
    }


def invariance_table(controller: LFBTurningController, yaw_rates, starts, **run) -> list[dict]:
    """:func:`invariance_at` at each of the ``yaw_rates`` (rad/s)."""
    return [invariance_at(controller, w, starts, **run) for w in yaw_rates]


def largest_invariant_rate(
    controller: LFBTurningController, starts, low: float, high: float, steps: int = 4, **run
) -> tuple[float, float]:
    """A bracket (rad/s) of the yaw rate past which the planar set stops being invariant from
    ``starts``: bisection ``steps`` times between ``low`` (not left there) and ``high`` (left),
    on :func:`invariance_at`'s largest planar V1/K above 1."""
    for _ in range(steps):
        mid = 0.5 * (low + high)
        left = invariance_at(controller, mid, starts, **run)["max_planar_level_ratio"] > 1.0
        low, high = (low, mid) if left else (mid, high)
    return low, high
