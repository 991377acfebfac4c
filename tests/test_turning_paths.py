"""Paths (twr.sim.paths) and the pure-pursuit tracker (twr.sim.pursuit): the built-ins have the
sizes docs/turning.md gives, distances and projections are those of plane geometry, the
pursuit arc through a point of a circle is that circle, and the tracker keeps its bounds."""

import math

import numpy as np
import pytest

from tolerances import SAME_FORMULA
from twr import preset
from twr.plants.turning import POSE_X, POSE_Y, PSI, V
from twr.sim import paths
from twr.sim.paths import Path, builtin_path, load_path
from twr.sim.pursuit import PurePursuit, pursuit_curvature, pursuit_for_robot
from twr.sim.references import liftoff_product

#: A polyline of n chords of a circle is shorter than it by (pi/n)^2 / 6, relative.
CHORDS = 1e-4


def test_the_built_in_paths_have_their_documented_sizes():
    eight = builtin_path("figure-eight")
    R = paths.FIGURE_EIGHT_RADIUS_M
    assert eight.length == pytest.approx(4 * math.pi * R, rel=CHORDS)
    x0, y0, heading = eight.start  # along the first chord: half its angle from +X
    assert (x0, y0) == (0.0, 0.0) and heading == pytest.approx(
        math.pi / (len(eight.points) // 2), rel=SAME_FORMULA
    )
    np.testing.assert_allclose(eight.end, [0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(eight.points[:, 1].max(), 2 * R, rtol=CHORDS)
    np.testing.assert_allclose(eight.points[:, 1].min(), -2 * R, rtol=CHORDS)
    lane = builtin_path("lane-change")
    total = 2 * paths.LANE_CHANGE_STRAIGHT_M + paths.LANE_CHANGE_LENGTH_M
    np.testing.assert_allclose(lane.end, [total, paths.LANE_CHANGE_WIDTH_M], atol=1e-12)
    assert lane.start == (0.0, 0.0, 0.0) and lane.length > total


def test_distance_point_and_projection_are_plane_geometry():
    path = Path([[0.0, 0.0], [2.0, 0.0], [2.0, 1.0]])
    assert path.length == 3.0
    np.testing.assert_allclose(path.point_at([0.5, 2.5, 9.0]), [[0.5, 0], [2, 0.5], [2, 1]])
    np.testing.assert_allclose(
        path.distance([[1.0, 0.3], [3.0, 0.5], [-1.0, 0.0]]), [0.3, 1.0, 1.0]
    )
    arc, dist = path.project([[1.9, 0.8]], [0.0], [3.0])
    assert arc[0] == pytest.approx(2.8) and dist[0] == pytest.approx(0.1)
    # a window before the corner keeps the first segment: its end is the closest point there
    arc, dist = path.project([[1.9, 0.8]], [0.0], [1.5])
    assert arc[0] == 1.5 and dist[0] == pytest.approx(math.hypot(0.4, 0.8))


def test_the_window_keeps_the_branch_of_a_crossing():
    eight = builtin_path("figure-eight")
    half = eight.length / 2  # the origin again, the crossing
    for progress, expected in ((0.0, 0.0), (half, half)):
        arc, dist = eight.project([[0.0, 0.0]], [progress - 1.0], [progress + 1.0])
        assert arc[0] == pytest.approx(expected, abs=1e-9) and dist[0] < 1e-12


def test_path_files_csv_and_toml_are_the_same_path(tmp_path):
    csv = tmp_path / "p.csv"
    csv.write_text("x_m,y_m\n0,0\n1,0\n1,2\n")
    toml = tmp_path / "p.toml"
    toml.write_text("[path]\nx_m = [0, 1, 1]\ny_m = [0.0, 0, 2]\n")
    np.testing.assert_array_equal(load_path(csv).points, load_path(toml).points)


@pytest.mark.parametrize("phi", [0.3, 1.0, 2.5])
def test_the_pursuit_arc_through_a_point_of_a_circle_is_the_circle(phi):
    """From a point of a circle of radius R, heading along it, the target a chord further on
    the circle: 2 sin(alpha)/L = 1/R (alpha = phi/2, L = 2 R sin(phi/2))."""
    R, start = 1.7, 0.4
    on = np.array([[R * math.cos(start), R * math.sin(start)]])
    target = np.array([[R * math.cos(start + phi), R * math.sin(start + phi)]])
    curvature, distance = pursuit_curvature(on, np.array([start + math.pi / 2]), target)
    assert curvature[0] == pytest.approx(1.0 / R, rel=SAME_FORMULA)
    assert distance[0] == pytest.approx(2 * R * math.sin(phi / 2), rel=SAME_FORMULA)


def test_the_tracker_keeps_its_bounds():
    params = preset("hobby")
    tracker = pursuit_for_robot(builtin_path("figure-eight"), params, 1.5)
    assert tracker.max_lateral_acceleration == pytest.approx(0.5 * liftoff_product(params))
    run = tracker.start(200)
    rng = np.random.default_rng(5)
    states = np.zeros((200, 8))
    states[:, [POSE_X, POSE_Y]] = rng.uniform(-1, 1, (200, 2))
    states[:, PSI] = rng.uniform(-math.pi, math.pi, 200)
    states[:, V] = rng.uniform(0, 1.5, 200)
    before = states[:, V].copy()
    for _ in range(5):
        sample = run.sample(0.0, states)
        assert np.all(
            np.abs(sample.speed - before) <= tracker.acceleration * tracker.period * (1 + 1e-12)
        )
        assert np.all(np.abs(sample.yaw_rate) <= tracker.max_yaw_rate)
        assert np.all(
            np.abs(sample.speed * sample.yaw_rate) <= tracker.max_lateral_acceleration * (1 + 1e-12)
        )
        before = sample.speed
    with pytest.raises(ValueError, match="lookahead must be a finite number > 0 m"):
        PurePursuit(tracker.path, 1.0, -1.0, 1.0)
