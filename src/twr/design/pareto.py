"""LQR baseline families and the LQR Pareto front of settling time against control demand.

A comparison with one LQR says something about that LQR. Here the baselines are families:
each is a set of base weights (Q = diag(q_speed, q_pitch, q_rate) on (xdot - xdot_ref,
theta, thetadot), R = r, units as in :data:`twr.design.LQR_BASE_WEIGHTS`) and the weight that
a protocol tunes. And the front: over a grid of weights, every LQR run from the same start,
its loop settling time against its peak torque, its integral of T^2 and its pitch ISE; a
design that lies *beyond* the front (less of a cost at the same settling time than any LQR of
the grid) demands less than every LQR, one *inside* it is beaten by some LQR.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np

from twr.design import LQR_BASE_WEIGHTS, lqr_family
from twr.params import RobotParams, finite_real, real_array, real_values

__all__ = [
    "LQRFamily",
    "FAMILIES",
    "FRONT_COSTS",
    "lqr_grid",
    "refined_weights",
    "log_steps",
    "run_metrics",
    "front",
    "place_on_front",
]


@dataclass(frozen=True)
class LQRFamily:
    """A family of LQR baselines: base weights over :data:`LQR_BASE_WEIGHTS`, the weight the
    equal-settling-time protocol tunes (with its bracket) and the one the equal-initial-torque
    protocol tunes."""

    name: str
    description: str
    weights: dict
    settling_parameter: str = "q_speed"
    settling_bounds: tuple[float, float] = (0.3, 30.0)
    torque_parameter: str = "r"
    torque_bounds: tuple[float, float] = (1e-10, 1e4)

    def base(self) -> dict:
        """The family's base weights (the baseline's, overridden)."""
        return {**LQR_BASE_WEIGHTS, **self.weights}


#: The baseline families of the comparisons.
FAMILIES: tuple[LQRFamily, ...] = (
    LQRFamily("bryson", "Bryson's rule (the baseline): 1 m/s, 0.01 rad, 1 rad/s, 10 N m", {}),
    LQRFamily(
        "rate_weighted", "pitch rate weighted as 0.03 rad/s (q_rate = 1000)", {"q_rate": 1e3}
    ),
    LQRFamily(
        "cheap_control",
        "cheap control: torque weighted as 300 N m (r = 1e-5)",
        {"r": 1e-5},
        torque_parameter="q_pitch",
        torque_bounds=(1e-2, 1e12),
    ),
    LQRFamily(
        "speed_weighted",
        "speed weighted as 0.3 m/s (q_speed = 10); the settling protocol tunes r "
        "(heavier speed weights fall from 85 degrees for every r)",
        {"q_speed": 10.0},
        settling_parameter="r",
        settling_bounds=(1e-4, 1.0),
    ),
)

#: The costs of the front: metric key of :func:`run_metrics`, label, unit.
FRONT_COSTS = (
    ("peak_torque_Nm", "peak |T|", "N m"),
    ("torque_energy_N2m2s", "∫T² dt", "N² m² s"),
    ("ise_pitch_rad2s", "pitch ISE", "rad² s"),
)


def lqr_grid(params: RobotParams, q_speed, q_rate, r) -> list:
    """One LQR per combination of the given weights (q_pitch at the baseline's: only ratios
    of Q to R matter), each with ``weights`` set."""
    axes = [_axis(v, name) for v, name in ((q_speed, "q_speed"), (q_rate, "q_rate"), (r, "r"))]
    return [
        lqr_family(params, q_speed=float(a), q_rate=float(b), r=float(c))
        for a, b, c in itertools.product(*axes)
    ]


def _axis(values, name: str) -> np.ndarray:
    """The values of one axis of a grid: 1-D finite real numbers."""
    values = real_array(values, name)
    if values.ndim != 1:
        raise ValueError(f"{name} must be 1-D; got shape {values.shape}")
    return values


def refined_weights(front_weights, steps, known) -> list[tuple[float, float, float]]:
    """Weights (q_speed, q_rate, r) around each front member ``front_weights``, ``steps`` away
    in log10 of each weight (a step of 0 leaves that weight alone): along each axis and on the
    (q_speed, r) diagonals, the directions in which the front moves most. ``known`` weights
    (rounded to 12 digits) are left out; the new ones are returned in a stable order."""
    a, b, c = real_array(steps, "steps", last=3)
    front_weights = real_array(front_weights, "front_weights", last=3)
    known = real_array(known, "known", last=3)
    moves = [(a, 0, 0), (-a, 0, 0), (0, b, 0), (0, -b, 0), (0, 0, c), (0, 0, -c)]
    moves += [(a, 0, c), (a, 0, -c), (-a, 0, c), (-a, 0, -c)]
    seen = {_key(w) for w in known}
    out = []
    for w in front_weights:
        for move in moves:
            if not any(move):
                continue
            new = tuple(float(x) * 10.0**d for x, d in zip(w, move, strict=True))
            if _key(new) not in seen:
                seen.add(_key(new))
                out.append(new)
    return out


def _key(weights) -> tuple:
    return tuple(float(f"{float(x):.12g}") for x in weights)


def log_steps(*axes) -> tuple[float, ...]:
    """Half the median log10 spacing of each weight's grid axis (0 for an axis of one value)."""
    out = []
    for axis in axes:
        values = _axis(axis, "axes")
        if np.any(values <= 0):
            raise ValueError(f"axes must hold weights > 0 (their log10 spacing); got {values}")
        values = np.log10(np.sort(values))
        out.append(float(np.median(np.diff(values))) / 2 if values.size > 1 else 0.0)
    return tuple(out)


def run_metrics(traj) -> dict:
    """Loop settling time (s, NaN if not settled), peak |T| (N m), ∫T² dt (N² m² s) and pitch
    ISE (rad² s) of one run (:func:`twr.analysis.metrics.summary`: accumulated at every step)."""
    from twr.analysis.metrics import summary
    from twr.design.matching import loop_settling_time

    m = summary(traj)
    return {
        "loop_settling_s": loop_settling_time(traj),
        **{k: m[k] for k in ("peak_torque_Nm", "torque_energy_N2m2s", "ise_pitch_rad2s")},
    }


def _points(settling, cost) -> tuple[np.ndarray, np.ndarray]:
    """Settling times and costs of the grid's points: 1-D real numbers of one length (NaN
    where a point did not settle)."""
    s, c = real_array(settling, "settling", finite=False), real_array(cost, "cost", finite=False)
    if s.ndim != 1 or s.shape != c.shape:
        raise ValueError(f"settling and cost must be 1-D of one length; got {s.shape}, {c.shape}")
    return s, c


def front(settling, cost) -> np.ndarray:
    """Indices of the non-dominated points (no other point settles as fast or faster with a
    smaller cost), sorted by settling time; NaN points are left out."""
    s, c = _points(settling, cost)
    ok = np.nonzero(np.isfinite(s) & np.isfinite(c))[0]
    order = ok[np.lexsort((c[ok], s[ok]))]
    keep, best = [], math.inf
    for i in order:
        if c[i] < best:
            keep.append(int(i))
            best = c[i]
    return np.array(keep, dtype=int)


def place_on_front(settling, cost, point_settling: float, point_cost: float) -> dict:
    """Where a point lies against the front: ``front_cost`` = the least cost of a grid point
    settling no later than it (NaN if none does), ``ratio`` = its cost over that, and
    ``position`` = ``beyond`` (ratio < 1: no LQR of the grid settling as fast costs as
    little), ``inside`` (ratio > 1: some LQR settles as fast for less) or ``on`` (within 1 %),
    ``no LQR as fast`` when none settles by then, ``not settled`` for a point that did not."""
    s, c = _points(settling, cost)
    real_values(point_settling, "point_settling")  # NaN: the point did not settle
    point_cost = finite_real(point_cost, "point_cost", positive=True)
    if not math.isfinite(point_settling):
        return {"front_cost": math.nan, "ratio": math.nan, "position": "not settled"}
    ok = np.isfinite(s) & np.isfinite(c) & (s <= point_settling)
    if not ok.any():
        return {"front_cost": math.nan, "ratio": math.nan, "position": "no LQR as fast"}
    f = float(np.min(c[ok]))
    ratio = point_cost / f
    position = "on" if abs(ratio - 1) <= 0.01 else ("beyond" if ratio < 1 else "inside")
    return {"front_cost": f, "ratio": float(ratio), "position": position}
