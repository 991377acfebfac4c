"""Paths on the floor for the turning robot to drive: a polyline of waypoints (m, in the floor's
X, Y axes), its arc length, the point at an arc length, the projection of a position onto it
and the distance to it (the cross-track error); the built-in paths and the path files.

Built-in paths (docs/turning.md, section 10), sampled every :data:`BUILTIN_SPACING_M`:

- ``figure-eight``: two circles of radius :data:`FIGURE_EIGHT_RADIUS_M` tangent to the X axis
  at the origin, the left one (centre (0, R)) driven first, counter-clockwise, then the right
  one (centre (0, -R)) clockwise, back to the origin heading +X: 4 pi R = 25.1 m;
- ``lane-change``: :data:`LANE_CHANGE_STRAIGHT_M` along +X, a shift of
  :data:`LANE_CHANGE_WIDTH_M` to the left over :data:`LANE_CHANGE_LENGTH_M` (half a cosine),
  and the same straight again: 14 m along X.

A path file is a CSV file with the header ``x_m,y_m`` or a TOML file with a table ``[path]``
of the arrays ``x_m`` and ``y_m`` (:mod:`.columns`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path as FilePath

import numpy as np

from twr.sim.columns import read_columns

__all__ = [
    "Path",
    "BUILTIN_PATHS",
    "BUILTIN_SPACING_M",
    "FIGURE_EIGHT_RADIUS_M",
    "LANE_CHANGE_STRAIGHT_M",
    "LANE_CHANGE_WIDTH_M",
    "LANE_CHANGE_LENGTH_M",
    "COORDINATE_LIMIT_M",
    "builtin_path",
    "load_path",
    "path_of",
]

#: Waypoint spacing of the built-in paths, m.
BUILTIN_SPACING_M = 0.05
#: Radius of each circle of the figure-eight, m.
FIGURE_EIGHT_RADIUS_M = 2.0
#: The lane change: straight before and after, lateral shift and the length it takes, m.
LANE_CHANGE_STRAIGHT_M = 4.0
LANE_CHANGE_WIDTH_M = 1.0
LANE_CHANGE_LENGTH_M = 6.0
#: Largest |X| or |Y| of a waypoint, m.
COORDINATE_LIMIT_M = 1.0e4


@dataclass(frozen=True, eq=False)
class Path:
    """A polyline of at least two waypoints, no two consecutive ones equal, validated on
    construction (``ValueError`` naming the waypoint).

    Parameters
    ----------
    points : array (n, 2)
        Waypoints (X, Y), m.
    name : str
        What it is, for messages and reports.
    """

    points: np.ndarray
    name: str = "path"
    _cumulative: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        points = np.array(self.points, dtype=float)
        if points.ndim != 2 or points.shape[1] != 2:
            raise ValueError(
                f"{self.name}: waypoints must be (X, Y) pairs; got shape {points.shape}"
            )
        if len(points) < 2:
            raise ValueError(f"{self.name} must have at least 2 waypoints; got {len(points)}")
        bad = ~np.all(np.isfinite(points), axis=1) | np.any(
            np.abs(points) > COORDINATE_LIMIT_M, axis=1
        )
        if np.any(bad):
            i = int(np.flatnonzero(bad)[0])
            raise ValueError(
                f"{self.name}: waypoint {i + 1} must be finite numbers in "
                f"[-{COORDINATE_LIMIT_M:g}, {COORDINATE_LIMIT_M:g}] m; got {points[i].tolist()}"
            )
        steps = np.hypot(*np.diff(points, axis=0).T)
        if np.all(steps == 0.0):
            raise ValueError(f"{self.name}: all {len(points)} waypoints are the same point")
        if np.any(steps == 0.0):
            i = int(np.flatnonzero(steps == 0.0)[0])
            raise ValueError(
                f"{self.name}: waypoints {i + 1} and {i + 2} are the same point "
                f"{points[i].tolist()}; consecutive waypoints must differ"
            )
        points.setflags(write=False)
        object.__setattr__(self, "points", points)
        object.__setattr__(self, "_cumulative", np.concatenate([[0.0], np.cumsum(steps)]))

    @property
    def length(self) -> float:
        """Its arc length, m."""
        return float(self._cumulative[-1])

    @property
    def start(self) -> tuple[float, float, float]:
        """(X, Y, heading): its first waypoint (m) and the direction of its first segment (rad)."""
        (x0, y0), (x1, y1) = self.points[0], self.points[1]
        return float(x0), float(y0), math.atan2(y1 - y0, x1 - x0)

    @property
    def end(self) -> np.ndarray:
        """Its last waypoint (X, Y), m."""
        return self.points[-1]

    def point_at(self, arc) -> np.ndarray:
        """The points (..., 2) at the arc lengths ``arc`` (m, clipped to [0, length])."""
        arc = np.clip(np.asarray(arc, dtype=float), 0.0, self.length)
        i = np.clip(
            np.searchsorted(self._cumulative, arc, side="right") - 1, 0, len(self.points) - 2
        )
        seg = self._cumulative[i + 1] - self._cumulative[i]
        frac = (arc - self._cumulative[i]) / seg
        return self.points[i] + frac[..., None] * (self.points[i + 1] - self.points[i])

    def _segments(self, xy):
        """Per position and segment: the arc length of the closest point and the distance to it
        ((N, S) each) of the positions ``xy`` (N, 2)."""
        a, b = self.points[:-1], self.points[1:]
        ab = b - a
        rel = xy[:, None, :] - a[None, :, :]
        frac = np.clip(np.einsum("nsk,sk->ns", rel, ab) / np.einsum("sk,sk->s", ab, ab), 0.0, 1.0)
        closest = a[None] + frac[..., None] * ab[None]
        dist = np.hypot(*(xy[:, None, :] - closest).transpose(2, 0, 1))
        arc = (
            self._cumulative[:-1][None]
            + frac * (self._cumulative[1:] - self._cumulative[:-1])[None]
        )
        return arc, dist

    def distance(self, xy) -> np.ndarray:
        """The distance (m) of the positions ``xy`` (N, 2) from the polyline: the cross-track
        error, the nearest of all its segments (where the path crosses itself, either)."""
        xy = np.asarray(xy, dtype=float).reshape(-1, 2)
        return np.min(self._segments(xy)[1], axis=1)

    def project(self, xy, low, high) -> tuple[np.ndarray, np.ndarray]:
        """(arc length, distance) of the closest point to each position ``xy`` (N, 2) among the
        points of arc length in [low, high] (N,) (a window that keeps a self-crossing path's
        progress on the right branch)."""
        xy = np.asarray(xy, dtype=float).reshape(-1, 2)
        arc, dist = self._segments(xy)
        # a segment counts when it overlaps the window; its closest point is clipped into it
        starts, ends = self._cumulative[:-1][None], self._cumulative[1:][None]
        low, high = np.asarray(low, dtype=float)[:, None], np.asarray(high, dtype=float)[:, None]
        inside = (ends >= low) & (starts <= high)
        clipped = np.clip(arc, low, high)
        moved = clipped != arc
        if np.any(moved & inside):  # the distance to the clipped point instead
            pts = self.point_at(clipped)
            dist = np.where(moved, np.hypot(*(xy[:, None, :] - pts).transpose(2, 0, 1)), dist)
        dist = np.where(inside, dist, np.inf)
        best = np.argmin(dist, axis=1)
        rows = np.arange(len(xy))
        return clipped[rows, best], dist[rows, best]

    def describe(self) -> dict:
        """Its name, number of waypoints, length (m), start and end."""
        x0, y0, heading = self.start
        return {
            "name": self.name,
            "waypoints": len(self.points),
            "length_m": self.length,
            "start_m": [x0, y0],
            "start_heading_deg": math.degrees(heading),
            "end_m": self.end.tolist(),
        }


def _figure_eight() -> np.ndarray:
    R = FIGURE_EIGHT_RADIUS_M
    n = int(round(2.0 * math.pi * R / BUILTIN_SPACING_M))
    phase = np.linspace(0.0, 2.0 * math.pi, n + 1)
    left = np.column_stack([R * np.sin(phase), R - R * np.cos(phase)])
    right = np.column_stack([R * np.sin(phase), -(R - R * np.cos(phase))])
    return np.vstack([left, right[1:]])


def _lane_change() -> np.ndarray:
    s, w, L = LANE_CHANGE_STRAIGHT_M, LANE_CHANGE_WIDTH_M, LANE_CHANGE_LENGTH_M
    total = 2.0 * s + L
    x = np.linspace(0.0, total, int(round(total / BUILTIN_SPACING_M)) + 1)
    shift = np.clip((x - s) / L, 0.0, 1.0)
    return np.column_stack([x, 0.5 * w * (1.0 - np.cos(math.pi * shift))])


#: The built-in paths by name.
BUILTIN_PATHS = {"figure-eight": _figure_eight, "lane-change": _lane_change}


def builtin_path(name: str) -> Path:
    """The built-in path ``name`` (:data:`BUILTIN_PATHS`)."""
    try:
        make = BUILTIN_PATHS[name]
    except KeyError:
        raise ValueError(
            f"path must be one of {sorted(BUILTIN_PATHS)} or a file; got {name!r}"
        ) from None
    return Path(make(), name=name)


def load_path(path: str | FilePath) -> Path:
    """The path of a CSV or TOML path file (see the module)."""
    where = f"path file {path}"
    return Path(read_columns(path, "path file", ("x_m", "y_m"), "path"), name=where)


def path_of(text: str) -> Path:
    """A built-in path by name, or the path of the file ``text``."""
    if text in BUILTIN_PATHS:
        return builtin_path(text)
    if not FilePath(text).suffix:
        raise ValueError(
            f"PATH must be one of {sorted(BUILTIN_PATHS)} or a .csv or .toml file; got {text!r}"
        )
    return load_path(text)
