"""The settling search: it can only improve on the designed gains it is seeded with, its best
settling time is reproduced by an independent run on the numpy engine, and it scores only
certified starts."""

import math

import pytest

from twr import LFBController, preset, simulate
from twr.controllers.lfb import LFBGains
from twr.design import design_lfb
from twr.design.matching import loop_settling_time
from twr.design.settling_search import (
    HORIZON_HOLD,
    SearchSettings,
    search_fastest_settling,
    settling_score,
    settling_text,
)

PARAMS = preset("paper")
SETTINGS = SearchSettings(t_final_pitch_s=30.0, dt_s=4e-3, popsize=3, maxiter=2)


def test_search_beats_or_equals_the_seeded_design_and_is_reproduced_on_numpy():
    found = search_fastest_settling(PARAMS, 86.0, SETTINGS, "pitch")
    designed = design_lfb(PARAMS, math.radians(86.0))
    seeded, _ = settling_score(PARAMS, designed, SETTINGS, "pitch")
    assert found["certified"]
    assert found["score_s"] <= seeded
    assert found["search_pitch_settling_s"] == found["score_s"]  # settled within the horizon
    gains = LFBGains(k1=found["k1"], kd=found["kd"], kv=1.0, kw=found["kw"])
    tr = simulate(
        params=PARAMS,
        controller=LFBController(PARAMS, gains),
        initial_state=[0.0, 0.0, math.radians(SETTINGS.pitch0_deg), 0.0],
        t_final=SETTINGS.t_final_pitch_s,
        dt=SETTINGS.dt_s,
        record_every=5,
        speed_ref=SETTINGS.speed_ref_m_s,
        engine="numpy",
    )
    assert loop_settling_time(tr, "pitch") == pytest.approx(
        found["search_pitch_settling_s"], abs=1e-9
    )


def test_an_uncertified_start_scores_infinity():
    # a large kw makes 1/2 kw W^2 of the speed reference exceed the Omega_1 level
    gains = LFBGains(k1=design_lfb(PARAMS, math.radians(86.0)).k1, kd=1e-3, kv=1.0, kw=1e2)
    score, info = settling_score(PARAMS, gains, SETTINGS, "loop")
    assert score == math.inf and not info["certified"]


def test_the_tilt_must_certify_the_start():
    with pytest.raises(ValueError, match="theta_tilde_deg must be in"):
        search_fastest_settling(PARAMS, 80.0, SETTINGS, "pitch")


def test_a_result_says_how_hard_it_searched_and_is_re_evaluated_at_the_reporting_step():
    settings = SearchSettings(
        t_final_pitch_s=30.0,
        dt_s=4e-3,
        popsize=3,
        maxiter=2,
        seeds=(7,),
        report_dt_s=1e-3,
        budgets=[(2, 1)],
    )
    found = search_fastest_settling(PARAMS, 86.0, settings, "pitch")
    searches = [(r["popsize"], r["maxiter"], r["seed"]) for r in found["per_seed"]]
    assert searches == [(3, 2, settings.seed), (3, 2, 7), (2, 1, settings.seed), (2, 1, 7)]
    assert found["runs"] == sum(r["runs"] for r in found["per_seed"])
    runs = [r["runs"] for r in found["per_seed"]]
    assert runs[0] == runs[1] > runs[2] == runs[3] > 0  # the smaller budget ran fewer
    assert found["score_s"] == min(r["score_s"] for r in found["per_seed"])
    assert f"the best found with {found['runs']} runs (2 seed(s) x 2 budget(s)" in found["evidence"]
    assert "popsize/generations 3/2, 2/1" in found["evidence"]
    # the reported number is the optimum run again at 1 ms over twice the horizon
    gains = LFBGains(k1=found["k1"], kd=found["kd"], kv=1.0, kw=found["kw"])
    tr = simulate(
        params=PARAMS,
        controller=LFBController(PARAMS, gains),
        initial_state=[0.0, 0.0, math.radians(settings.pitch0_deg), 0.0],
        t_final=60.0,
        dt=1e-3,
        record_every=5,
        speed_ref=settings.speed_ref_m_s,
    )
    assert found["report_t_final_s"] == pytest.approx(60.0)
    assert found["pitch_settling_s"] == pytest.approx(loop_settling_time(tr, "pitch"), abs=1e-9)


def test_a_settling_time_at_the_end_of_the_run_is_more_than_the_horizon():
    designed = design_lfb(PARAMS, math.radians(86.0))
    _, long = settling_score(PARAMS, designed, SETTINGS, "pitch", horizon_factor=3.0)
    settled = long["pitch_s"]
    assert math.isfinite(settled) and not long["pitch_cut"]
    # a horizon that ends soon after the band is entered: the time is cut by it
    short = SearchSettings(
        t_final_pitch_s=round(settled * (1 + HORIZON_HOLD / 2) / 4e-3) * 4e-3,
        dt_s=4e-3,
        popsize=3,
        maxiter=2,
    )
    _, cut = settling_score(PARAMS, designed, short, "pitch")
    assert cut["pitch_s"] == pytest.approx(settled) and cut["pitch_cut"]
    text = settling_text(
        {"pitch_settling_s": cut["pitch_s"], "pitch_settling_cut": True, "report_t_final_s": 9.0},
        "pitch",
    )
    assert text.startswith("more than the 9 s horizon")
