"""What a motor and a battery allow: the largest tilt a controller recovers from through the
motors, and the winding current it needs (the motor view of the torque-limit question).

Recovery is judged on a grid of starting tilts run as one batch (at rest, both signs are the
same by symmetry, so only positive tilts are run): a start recovers when the member completes
the horizon and ends within ``upright_deg`` of the upright. The largest recoverable tilt is
the largest grid tilt up to which every start recovers (the recoverable set need not be an
interval; the first failure ends it).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from twr.hardware.motor import MotorModel
from twr.params import finite_real, real_array, real_values
from twr.sim.simulate import SimStatus, simulate

__all__ = ["winding_current", "RecoveryResult", "tilt_grid", "recovery", "largest_recoverable_tilt"]


def winding_current(torque, motor: MotorModel):
    """Winding current of each motor (A) that gives the total wheel torque (N m):
    T / (2 eta N Kt)."""
    real_values(torque, "torque")
    return np.asarray(torque, dtype=float) / motor.wheel_torque_per_amp


class RecoveryResult(NamedTuple):
    """The largest recoverable tilt and what it takes."""

    #: Largest grid tilt up to which every start recovers, degrees (0 when none does).
    tilt_deg: float
    #: Grid step, degrees: the true limit lies below ``tilt_deg + step_deg``.
    step_deg: float
    #: Largest |winding current| of one motor over the recovering starts, A.
    worst_current_A: float
    #: Largest |wheel torque| of both motors over the recovering starts, N m.
    worst_torque_Nm: float
    #: Fraction of the recovering runs' integration steps at the supply or current limit
    #: (NaN for a run not recorded at every step: samples would skip the steps between).
    saturated_fraction: float


def tilt_grid(step_deg: float, max_deg: float) -> np.ndarray:
    """The starting tilts step, 2 step, ... up to ``max_deg``, degrees (validated)."""
    step_deg = finite_real(step_deg, "step_deg", "degrees", positive=True)
    max_deg = finite_real(max_deg, "max_deg", "degrees")
    if not (0 < step_deg <= max_deg < 90):
        raise ValueError(
            f"step_deg and max_deg must satisfy 0 < step_deg <= max_deg < 90 degrees; got "
            f"{step_deg!r}, {max_deg!r}"
        )
    return np.arange(1, int(max_deg / step_deg) + 1) * step_deg


def recovery(traj, tilts, motor: MotorModel | None, upright_deg: float = 1.0) -> RecoveryResult:
    """Judge a batch ``traj`` whose members started at rest at ``tilts`` (degrees, the
    :func:`tilt_grid`), in order: the largest tilt up to which every start recovers and what
    the recovering starts took."""
    tilts = real_array(tilts, "tilts")
    if tilts.shape != traj.state.shape[:1]:
        raise ValueError(f"tilts must hold one start per member of traj; got {tilts.shape}")
    upright_deg = finite_real(upright_deg, "upright_deg", "degrees", positive=True, high=90.0)
    step = float(tilts[0])
    final = np.abs(np.degrees(traj.state[:, -1, 2]))
    ok = (traj.status == SimStatus.COMPLETED) & (final < upright_deg)
    count = len(tilts) if ok.all() else int(np.argmin(ok))
    if count == 0:
        return RecoveryResult(0.0, step, math.nan, math.nan, math.nan)
    torque = traj.torque[:count]
    if traj.step_metrics is None:
        raise ValueError("recovery needs the runs' step metrics (a trajectory of twr.simulate)")
    # the peak over every step, not over the samples
    worst_torque = float(np.nanmax(np.atleast_1d(traj.step_metrics["peak_torque_Nm"])[:count]))
    current = math.nan if motor is None else worst_torque / motor.wheel_torque_per_amp
    saturated = math.nan
    if traj.meta.get("record_every") == 1:
        saturated = float(np.mean(traj.saturated[:count][np.isfinite(torque)]))
    return RecoveryResult(float(tilts[count - 1]), step, current, worst_torque, saturated)


def largest_recoverable_tilt(
    *,
    params,
    controller,
    motor: MotorModel | None,
    t_final: float = 10.0,
    control_period: float | None = 0.005,
    step_deg: float = 1.0,
    max_deg: float = 89.0,
    upright_deg: float = 1.0,
    **simulate_kwargs,
) -> RecoveryResult:
    """Largest starting tilt (at rest) from which ``controller`` brings the robot upright
    through ``motor`` (None: the ideal torque), on a grid of ``step_deg`` up to ``max_deg``.

    The worst current is computed with ``motor`` (with ``motor=None`` it is NaN). Further
    keywords go to :func:`twr.simulate` (``torque_limit``, ``instruments``, ...).
    """
    tilts = tilt_grid(step_deg, max_deg)
    starts = np.zeros((len(tilts), 4))
    starts[:, 2] = np.radians(tilts)
    traj = simulate(
        params=params,
        controller=controller,
        initial_state=starts,
        t_final=t_final,
        control_period=control_period,
        motor=motor,
        **simulate_kwargs,
    )
    return recovery(traj, tilts, motor, upright_deg)
