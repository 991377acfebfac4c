"""The Pareto front keeps exactly the non-dominated points, a design is placed against it
correctly, and the baseline families are LQRs of the weights they name."""

import math

import numpy as np
import pytest

from tolerances import SAME_FORMULA
from twr import preset
from twr.analysis.judges import VERDICTS, verdict_over_families
from twr.design import LQR_BASE_WEIGHTS
from twr.design.pareto import FAMILIES, front, lqr_grid, place_on_front

PARAMS = preset("paper")


def test_front_keeps_exactly_the_non_dominated_points():
    rng = np.random.default_rng(7)
    s, c = rng.uniform(1, 10, 200), rng.uniform(1, 10, 200)
    s[5] = math.nan
    idx = set(front(s, c).tolist())
    for i in range(len(s)):
        if not math.isfinite(s[i]):
            assert i not in idx
            continue
        dominated = np.any((s <= s[i]) & (c < c[i]) & np.isfinite(s))
        assert (i in idx) == (not dominated)


def test_a_point_is_placed_beyond_inside_or_on_the_front():
    s, c = np.array([1.0, 2.0, 4.0]), np.array([10.0, 5.0, 2.0])
    assert place_on_front(s, c, 2.5, 4.0)["position"] == "beyond"
    assert place_on_front(s, c, 2.5, 6.0)["position"] == "inside"
    assert place_on_front(s, c, 2.5, 5.0)["position"] == "on"
    assert place_on_front(s, c, 0.5, 1.0)["position"] == "no LQR as fast"
    assert place_on_front(s, c, math.nan, 1.0)["position"] == "not settled"


def test_grid_and_families_are_lqrs_of_their_weights():
    grid = lqr_grid(PARAMS, [1.0, 10.0], [1.0], [1e-2, 1e-3])
    assert len(grid) == 4
    assert all(np.max(g.closed_loop_eigenvalues().real) < 0 for g in grid)
    assert {g.weights["q_pitch"] for g in grid} == {LQR_BASE_WEIGHTS["q_pitch"]}
    names = [f.name for f in FAMILIES]
    assert names[0] == "bryson" and len(set(names)) == len(names) >= 4
    assert FAMILIES[0].base() == LQR_BASE_WEIGHTS


def test_family_verdict_counts_only_matched_families():
    rows = [
        {"family": "a", "matched": True, "x": 1},
        {"family": "b", "matched": True, "x": 0},
        {"family": "c", "matched": False},
    ]
    assert verdict_over_families(rows, lambda r: r["x"] == 1)[1] == 1
    assert verdict_over_families(rows, lambda r: True)[1] == 0
    text, k = verdict_over_families(rows, lambda r: False)
    assert k == 2 and "not matched: c" in text
    text, k = verdict_over_families([rows[2]], lambda r: True)
    assert VERDICTS[k] == "not tested" and "not made" in text


def test_the_front_is_refined_between_grid_points():
    """Each front member's neighbours at the given log steps along each weight and on the
    (q_speed, r) diagonals, none twice and none already run."""
    from twr.design.pareto import log_steps, refined_weights

    steps = log_steps([0.1, 1.0, 10.0], [100.0], [1e-4, 1e-2])
    assert steps == pytest.approx((0.5, 0.0, 1.0), rel=SAME_FORMULA)
    known = [(1.0, 100.0, 1e-3), (10.0, 100.0, 1e-3)]
    new = refined_weights([known[0]], (1.0, 0.0, 1.0), known)
    assert len(new) == 7  # 4 along q_speed and r, 4 diagonals, less the one already known
    assert (10.0, 100.0, 1e-3) not in new and (0.1, 100.0, 1e-2) in new
    again = refined_weights([known[0], known[0]], (1.0, 0.0, 1.0), known)
    assert again == new
