"""The arena's protocol as data: the run every score is made of, what "success" is, and the
sizes of the full and the quick arena (docs/arena.md says the same in words).

Every run is the sampled loop at :attr:`Sizes.control_period_s` (200 Hz) with the torque
held between samples, integrated by RK4 at :attr:`Sizes.dt_s`, from rest at a tilt, at a
zero speed reference, over :attr:`Sizes.horizon_s`.

**Success** (:func:`succeeded`), the one definition every score counts:

1. the run completes the horizon: |theta| stays below the fall angle (90 deg) at every
   integration step, and the law never reports its singularity, a non-finite state or
   torque, and the integration never fails (a numerical failure is its own outcome, never
   a fall, and is not a success);
2. it has settled by the end: at the last integration step |theta| <= 2 deg and
   |xdot - xdot_ref| <= 0.1 m/s (:data:`PITCH_BAND_DEG`, :data:`SPEED_BAND_M_S`).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from twr.plants.model import THETA, XDOT
from twr.sim.loop import SimStatus

__all__ = [
    "PITCH_BAND_DEG",
    "SPEED_BAND_M_S",
    "FALL_ANGLE_DEG",
    "OUTCOMES",
    "SUCCESS_RULE",
    "Sizes",
    "FULL",
    "QUICK",
    "sizes",
    "outcome",
    "succeeded",
]

#: Largest |theta| at the end of a successful run, deg.
PITCH_BAND_DEG = 2.0
#: Largest |xdot - xdot_ref| at the end of a successful run, m/s.
SPEED_BAND_M_S = 0.1
#: |theta| at which a run has fallen, deg.
FALL_ANGLE_DEG = 90.0

#: The outcome of one run: success, or why not.
OUTCOMES = ("success", "unsettled", "fell", "singular", "nonfinite", "numerical")

#: The rule in one line, as the output shows it.
SUCCESS_RULE = (
    f"success: the run completes the horizon (|theta| < {FALL_ANGLE_DEG:g} deg at every "
    f"step, no singularity, no non-finite value, no numerical failure) and ends with "
    f"|theta| <= {PITCH_BAND_DEG:g} deg and |xdot - xdot_ref| <= {SPEED_BAND_M_S:g} m/s"
)

_STATUS_OUTCOME = {
    SimStatus.FELL: "fell",
    SimStatus.SINGULAR: "singular",
    SimStatus.NONFINITE: "nonfinite",
    SimStatus.NUMERICAL: "numerical",
}


def outcome(status: int, final_state, speed_ref: float = 0.0) -> str:
    """One of :data:`OUTCOMES` for a run that ended with the :class:`SimStatus` ``status``
    and the state ``final_state`` (4,) at its last integration step."""
    if status != SimStatus.COMPLETED:
        return _STATUS_OUTCOME[SimStatus(status)]
    final = np.asarray(final_state, dtype=float)
    settled = (
        abs(final[THETA]) <= math.radians(PITCH_BAND_DEG)
        and abs(final[XDOT] - speed_ref) <= SPEED_BAND_M_S
    )
    return "success" if settled else "unsettled"


def succeeded(status: int, final_state, speed_ref: float = 0.0) -> bool:
    """Whether a run succeeded (the module's definition)."""
    return outcome(status, final_state, speed_ref) == "success"


@dataclass(frozen=True)
class Sizes:
    """How big an arena is: the run, the grids' resolution, the searches' budgets."""

    #: Horizon of every run, s.
    horizon_s: float
    #: RK4 step, s.
    dt_s: float
    #: Sampling period of every law, s (200 Hz).
    control_period_s: float
    #: Start tilt of every robustness run, deg, from rest.
    start_tilt_deg: float
    #: Resolution of the largest recovered tilt's bisection, deg.
    reach_resolution_deg: float
    #: Tilts of the coarse scan the bisection starts from (the first failure brackets it).
    reach_scan: int
    #: The nominal starts, as fractions of the law's own largest recovered tilt.
    start_fractions: tuple[float, ...]
    #: Tilt at which the nominal torque limit holds the body still, deg.
    limit_tilt_deg: float
    #: Candidates of the tuning search (each a run from every tuning start), the designed
    #: one included.
    tuning_candidates: int
    #: Starts of the tuning objective, deg.
    tuning_starts_deg: tuple[float, ...]
    #: Calls whose median is a law's step time.
    cost_calls: int
    #: Whether the grids are the quick ones (:mod:`twr.arena.kinds`).
    quick: bool
    #: Only the first this many values of each kind's grid (None: all of them; for tests).
    grid_values: int | None = None

    def to_dict(self) -> dict:
        return asdict(self)


FULL = Sizes(
    horizon_s=10.0,
    dt_s=5e-3,
    control_period_s=5e-3,
    start_tilt_deg=10.0,
    reach_resolution_deg=0.5,
    reach_scan=12,
    start_fractions=(0.25, 0.5, 0.75, 1.0),
    limit_tilt_deg=20.0,
    tuning_candidates=24,
    tuning_starts_deg=(5.0, 15.0),  # the limit leaves the laws a reach of 13-20 deg
    cost_calls=2001,
    quick=False,
)

QUICK = Sizes(
    horizon_s=3.0,  # a smoke run: too short for the LFB laws on the paper's robot to settle
    dt_s=5e-3,
    control_period_s=5e-3,
    start_tilt_deg=10.0,
    reach_resolution_deg=30.0,  # the scan's spacing: no bisection
    reach_scan=3,
    start_fractions=(0.5, 1.0),
    limit_tilt_deg=20.0,
    tuning_candidates=3,
    tuning_starts_deg=(10.0,),
    cost_calls=101,
    quick=True,
)


def sizes(quick: bool) -> Sizes:
    """:data:`QUICK` or :data:`FULL`."""
    return QUICK if quick else FULL
