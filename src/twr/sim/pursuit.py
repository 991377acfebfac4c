"""Pure pursuit: the outer loop that turns a path (:mod:`.paths`) into the speed and yaw-rate
references of the turning loop (R. C. Coulter, "Implementation of the pure pursuit path tracking
algorithm", Carnegie Mellon University, CMU-RI-TR-92-01, 1992; docs/turning.md, section 10).

At each sampling instant (the tracker's ``period``) it projects the robot's axle midpoint onto
the path, inside a window around its progress so far (so that a path which crosses itself, as
the figure-eight does, keeps the branch it is on), and aims at the point one ``lookahead``
further along. The arc through the robot, tangent to its heading, to that point has the
curvature

    k = 2 sin(alpha) / L,   alpha = the target's bearing from the heading, L its distance,

and the references are v = the cruise ``speed`` limited by the lateral acceleration
(sqrt(a_lat / |k|)), by stopping at the end (sqrt(2 a d), d the distance to go) and by the rate
``acceleration`` per second, and psidot = v k limited to ``max_yaw_rate`` and to a_lat / |v|, so
that |v psidot| never exceeds ``max_lateral_acceleration``: a turn the tracker asks for never
lifts a wheel when that is set below the lift-off product (:func:`pursuit_for_robot`). The run
of a member is done when it is within ``arrive_radius`` of the path's end after its last
lookahead.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from twr.params import RobotParams, finite_real
from twr.plants.turning import POSE_X, POSE_Y, PSI, V
from twr.sim.paths import Path
from twr.sim.references import SPEED_LIMIT, ReferenceSample, liftoff_product

__all__ = [
    "PurePursuit",
    "pursuit_curvature",
    "pursuit_for_robot",
    "LATERAL_FRACTION",
    "DEFAULT_PERIOD_S",
]

#: Share of the lift-off product (and of mu g, with a friction coefficient) that the tracker's
#: turns may use.
LATERAL_FRACTION = 0.5
#: The tracker's default sampling period, s (a 100 Hz outer loop).
DEFAULT_PERIOD_S = 0.01


def pursuit_curvature(xy, heading, target) -> tuple[np.ndarray, np.ndarray]:
    """(curvature 1/m, distance m) of the arc from the positions ``xy`` (N, 2) along the
    headings (N,) rad to the ``target`` points (N, 2): 2 sin(alpha) / L (0 at the target)."""
    delta = np.asarray(target, dtype=float) - np.asarray(xy, dtype=float)
    distance = np.hypot(delta[:, 0], delta[:, 1])
    bearing = np.arctan2(delta[:, 1], delta[:, 0]) - heading
    alpha = np.mod(bearing + math.pi, 2.0 * math.pi) - math.pi
    with np.errstate(divide="ignore", invalid="ignore"):
        curvature = np.where(distance > 1e-9, 2.0 * np.sin(alpha) / distance, 0.0)
    return curvature, distance


@dataclass(frozen=True, eq=False)
class PurePursuit:
    """The pure-pursuit tracker of a path (see the module), validated on construction.

    Parameters
    ----------
    path : Path
    speed : float
        Cruise speed, m/s, > 0.
    lookahead : float
        Distance along the path to the point aimed at, m, > 0.
    max_lateral_acceleration : float
        Bound on |v psidot|, m/s^2, > 0.
    max_yaw_rate : float
        Bound on |psidot|, rad/s, > 0.
    acceleration : float
        Largest change of the speed reference per second, m/s^2, > 0 (and the deceleration of
        the stop at the end).
    period : float
        Sampling period of the outer loop, s (a multiple of the loop's step).
    arrive_radius : float
        Distance from the path's end at which a run is done, m.
    """

    path: Path
    speed: float
    lookahead: float
    max_lateral_acceleration: float
    max_yaw_rate: float = 2.0
    acceleration: float = 0.5
    period: float = DEFAULT_PERIOD_S
    arrive_radius: float = 0.05

    def __post_init__(self) -> None:
        if not isinstance(self.path, Path):
            raise ValueError(f"path must be a twr.sim.paths.Path; got {self.path!r}")
        units = {
            "speed": "m/s",
            "lookahead": "m",
            "max_lateral_acceleration": "m/s^2",
            "max_yaw_rate": "rad/s",
            "acceleration": "m/s^2",
            "period": "s",
            "arrive_radius": "m",
        }
        for name, unit in units.items():
            object.__setattr__(
                self, name, finite_real(getattr(self, name), name, unit, positive=True)
            )
        if self.speed > SPEED_LIMIT:
            raise ValueError(f"speed must be at most {SPEED_LIMIT:g} m/s; got {self.speed:g}")

    def start(self, n: int) -> _PursuitRun:
        """The run of ``n`` members (their progress along the path and speed references)."""
        return _PursuitRun(self, n)

    def describe(self) -> dict:
        """The path and the tracker's settings (SI)."""
        return {
            "kind": "pure pursuit",
            "path": self.path.describe(),
            "speed_m_s": self.speed,
            "lookahead_m": self.lookahead,
            "max_lateral_acceleration_m_s2": self.max_lateral_acceleration,
            "max_yaw_rate_rad_s": self.max_yaw_rate,
            "acceleration_m_s2": self.acceleration,
            "period_s": self.period,
            "arrive_radius_m": self.arrive_radius,
        }


class _PursuitRun:
    """The tracker's state along a run of ``n`` members: each one's progress (arc length, m,
    never decreasing) and last speed reference (m/s)."""

    def __init__(self, tracker: PurePursuit, n: int):
        self.tracker = tracker
        self.progress = np.zeros(n)
        self.speed = None

    def sample(self, t: float, states) -> ReferenceSample:
        """The references of the states (N, 8) at time ``t`` (s)."""
        tr, path = self.tracker, self.tracker.path
        states = np.asarray(states, dtype=float)
        xy = states[:, [POSE_X, POSE_Y]]
        xy = np.where(np.isfinite(xy), xy, 0.0)  # an ended member: any value, it is not used
        if self.speed is None:
            self.speed = np.nan_to_num(states[:, V])
        # the window: a lookahead back, and ahead what the robot can drive in a few periods
        ahead = 2.0 * tr.lookahead + 4.0 * max(tr.speed, np.max(np.abs(self.speed))) * tr.period
        arc, _ = path.project(xy, self.progress - tr.lookahead, self.progress + ahead)
        self.progress = np.maximum(self.progress, arc)
        target_arc = np.minimum(self.progress + tr.lookahead, path.length)
        curvature, _ = pursuit_curvature(xy, states[:, PSI], path.point_at(target_arc))
        near_end = self.progress + tr.lookahead >= path.length
        to_end = np.hypot(*(path.end[None, :] - xy).T)
        to_go = np.where(near_end, to_end, path.length - self.progress)
        a_lat = tr.max_lateral_acceleration
        with np.errstate(divide="ignore"):
            wanted = np.minimum.reduce(
                [
                    np.full(len(xy), tr.speed),
                    np.sqrt(a_lat / np.abs(curvature)),
                    np.sqrt(2.0 * tr.acceleration * to_go),
                ]
            )
        step = tr.acceleration * tr.period
        self.speed = np.clip(wanted, self.speed - step, self.speed + step)
        with np.errstate(divide="ignore", invalid="ignore"):
            cap = np.minimum(tr.max_yaw_rate, a_lat / np.abs(self.speed))
        yaw_rate = np.clip(self.speed * curvature, -cap, cap)
        return ReferenceSample(self.speed.copy(), yaw_rate, near_end & (to_end < tr.arrive_radius))


def pursuit_for_robot(
    path: Path,
    params: RobotParams,
    speed: float,
    *,
    lookahead: float | None = None,
    mu: float | None = None,
    period: float = DEFAULT_PERIOD_S,
) -> PurePursuit:
    """The tracker of ``path`` at the cruise ``speed`` (m/s) for the robot ``params``: its turns
    limited to :data:`LATERAL_FRACTION` of the lift-off product (and of mu g with a friction
    coefficient ``mu``), its lookahead (m; default the track width 2 d or 1 s of cruise,
    whichever is longer)."""
    speed = finite_real(speed, "speed", "m/s", positive=True)
    a_lat = LATERAL_FRACTION * liftoff_product(params)
    if mu is not None:
        a_lat = min(a_lat, LATERAL_FRACTION * finite_real(mu, "mu", positive=True) * params.g)
    if lookahead is None:
        lookahead = max(2.0 * params.d, speed * 1.0)
    return PurePursuit(path, speed, lookahead, a_lat, period=period)
