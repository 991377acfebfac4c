"""Loop margins against an independent frequency-response computation, Kalman's condition on
LQR loops, the LFB's linearisation as the only linear law with its polynomial, and the
stability threshold found by bisection."""

import json
import math

import numpy as np
import pytest
from scipy.optimize import brentq, minimize_scalar

from tolerances import FINITE_DIFFERENCE, MARGIN_RECOMPUTATION, THRESHOLD_RTOL
from twr import LFBController, preset
from twr.analysis.margins import bisect_threshold, loop_gain, loop_margins
from twr.controllers.lqr import reduced_linearisation
from twr.design import design_lfb, lqr_family
from twr.design.matching import match_polynomial, numerical_closed_loop_polynomial

PARAMS = preset("paper")


def _L(K, w):
    """K (jw I - A)^-1 B by a linear solve at each frequency (no python-control)."""
    A, B = reduced_linearisation(PARAMS)
    n = A.shape[0]
    return np.array([(K @ np.linalg.solve(1j * x * np.eye(n) - A, B[:, 0])) for x in w])


def _independent(K):
    w = np.geomspace(1e-4, 1e4, 40001)
    mag = np.abs(_L(K, w))
    f = lambda x: abs(_L(K, [x])[0]) - 1.0  # noqa: E731
    cross = [brentq(f, w[i], w[i + 1], xtol=1e-14) for i in np.nonzero(np.diff(mag > 1))[0]]
    pm = [180.0 + math.degrees(np.angle(_L(K, [x])[0])) for x in cross]
    d = np.abs(1 + _L(K, w))
    i = int(np.argmin(d))
    lo, hi = w[max(i - 1, 0)], w[min(i + 1, len(w) - 1)]
    best = minimize_scalar(
        lambda x: abs(1 + _L(K, [x])[0]),
        bounds=(lo, hi),
        method="bounded",
        options={"xatol": 1e-12},
    )
    # |1 + L| -> 1 as w -> inf (strictly proper L): the infimum may lie at the high end
    far = abs(1 + _L(K, [1e9])[0])
    return cross, pm, min(best.fun, d[0], d[-1], far)


LOOPS = {
    "lfb_60": lambda: loop_gain(
        PARAMS, LFBController(PARAMS, design_lfb(PARAMS, math.radians(60)))
    ),
    "lfb_86": lambda: loop_gain(
        PARAMS, LFBController(PARAMS, design_lfb(PARAMS, math.radians(86)))
    ),
    "lqr_baseline": lambda: lqr_family(PARAMS).K,
    "lqr_cheap": lambda: lqr_family(PARAMS, r=1e-5).K,
}


@pytest.mark.parametrize("name", list(LOOPS))
def test_margins_agree_with_an_independent_frequency_scan(name):
    K = LOOPS[name]()
    m = loop_margins(PARAMS, K)
    cross, pm, sm = _independent(K)
    assert m.closed_loop_stable
    k = int(np.argmin([p / x for p, x in zip(pm, cross, strict=True)]))
    assert m.crossover_rad_s == pytest.approx(cross[k], rel=MARGIN_RECOMPUTATION)
    assert m.phase_margin_deg == pytest.approx(min(pm, key=abs), rel=MARGIN_RECOMPUTATION)
    assert m.min_return_difference == pytest.approx(sm, rel=MARGIN_RECOMPUTATION, abs=1e-9)
    # the delay margin puts a closed-loop pole on the imaginary axis: 1 + L(jw) e^{-jw tau} = 0
    w, tau = m.crossover_rad_s, m.delay_margin_s
    assert abs(1 + _L(K, [w])[0] * np.exp(-1j * w * tau)) < MARGIN_RECOMPUTATION


@pytest.mark.parametrize("weights", [{}, {"r": 1e-5}, {"q_rate": 1e3}, {"q_speed": 1e3}])
def test_lqr_loops_satisfy_kalmans_return_difference_condition(weights):
    m = loop_margins(PARAMS, lqr_family(PARAMS, **weights).K)
    assert m.min_return_difference >= 1 - MARGIN_RECOMPUTATION
    assert m.phase_margin_deg >= 60 - MARGIN_RECOMPUTATION


def test_the_lfb_linearisation_is_the_only_linear_law_with_its_polynomial_and_no_lqr():
    lfb = LFBController(PARAMS, design_lfb(PARAMS, math.radians(86)))
    K = loop_gain(PARAMS, lfb)
    placed = match_polynomial(PARAMS, lfb).controller.K
    np.testing.assert_allclose(K, placed, rtol=FINITE_DIFFERENCE)
    assert loop_margins(PARAMS, K).min_return_difference < 1  # not an LQR for any weights


def _rate(M, ctrl):
    return -np.max(np.roots(numerical_closed_loop_polynomial(PARAMS.replace(M=M), ctrl)).real)


def test_bisection_threshold_matches_the_root_of_the_slowest_rate():
    ctrl = LFBController(PARAMS, design_lfb(PARAMS, math.radians(86)))
    found = bisect_threshold(lambda M: _rate(M, ctrl) > 0, PARAMS.M, 100.0, rtol=THRESHOLD_RTOL)
    root = brentq(lambda M: _rate(M, ctrl), PARAMS.M, 100.0, xtol=1e-10)
    assert abs(found - root) <= THRESHOLD_RTOL * root
    assert PARAMS.M < found < 43.5  # the old grid point was not the threshold


def test_bisection_refuses_a_bracket_without_a_change():
    with pytest.raises(ValueError, match="must hold at lo"):
        bisect_threshold(lambda x: True, 1.0, 2.0)


@pytest.mark.parametrize(
    "command", [["region"], ["simulate", "--controller", "lqr", "--pitch0", "5", "--t-final", "1"]]
)
def test_cli_json_reports_the_margins_of_the_chosen_controller(capsys, command):
    import json

    from twr.cli import main

    assert main([*command, "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    m = loop_margins(PARAMS, np.array(data["linear_gain_K"]))
    for key in ("gain_margin_db", "phase_margin_deg", "delay_margin_s", "min_return_difference"):
        assert data[key] == pytest.approx(getattr(m, key), rel=MARGIN_RECOMPUTATION)
    if command[0] == "region":
        from twr.controllers.lfb import LFBGains

        gains = LFBGains(**{k: data[k] for k in ("k1", "kd", "kv", "kw")})
        expected = loop_gain(PARAMS, LFBController(PARAMS, gains))
    else:
        expected = data["K"]
    np.testing.assert_allclose(data["linear_gain_K"], expected, rtol=FINITE_DIFFERENCE)


def test_margins_of_a_reaction_plant_law_use_that_plants_linearisation(capsys):
    from tools import run_cli

    code, out, _ = run_cli(capsys, "region", "--plant", "reaction", "--json")
    data = json.loads(out)
    # the re-derived law stabilises the reaction plant; on the paper plant's linearisation
    # the same gains would not (the margins must be taken on the plant the law is for)
    assert code == 0 and data["plant"] == "reaction" and data["closed_loop_stable"] is True
    from twr.analysis.margins import controller_margins
    from twr.controllers.lfb_reaction import LFBReactionController
    from twr.design import lfb_gains
    from twr.params import preset

    p = preset("paper")
    ctrl = LFBReactionController(p, lfb_gains(p, "designed", None, "reaction"))
    assert controller_margins(p, ctrl, "reaction")["closed_loop_stable"] is True
    assert controller_margins(p, ctrl, "paper")["closed_loop_stable"] is False


@pytest.mark.parametrize(
    "K", [[-1e308, -100.0, -20.0], [-10.0, -1e308, -20.0], [1e154] * 3, [1e150] * 3]
)
def test_gains_beyond_double_precision_are_one_line_naming_k(K):
    """numpy's "Array must not contain infs or NaNs" and python-control's IndexError came
    through for such gains."""
    with pytest.raises(ValueError, match=r"^K = \[") as err:
        loop_margins(preset("paper"), K)
    assert len(str(err.value).splitlines()) == 1 and "infs" not in str(err.value)
