"""The claim rules: each verdict follows from the metrics by the threshold its rule states,
on either side of that threshold."""

import math

import pytest

from twr.analysis import claims
from twr.analysis.claims import CLAIM_SETTLING_S, FINAL_SPEED_TOL, ISE_MARGIN, judge_all

HOLDS, PARTLY, FAILS, NOT_TESTED = claims.VERDICTS


def _gain_set(**changes):
    base = {
        "status": "completed",
        "fell": False,
        "converged": True,
        "final_pitch_error_deg": 0.01,
        "final_speed_error_m_s": 0.001,
        "slowest_rate_per_s": 0.5,
        "loop_settling_time_s": 8.0,
        "settling_time_pitch_s": 5.0,
        "peak_speed_error_m_s": 0.2,
        "peak_speed_m_s": 0.7,
        "theta_tilde_deg": 86.0,
        "convergence_time_s": 40.0,
        "convergence_horizon_s": 100.0,
        "convergence_horizon_time_constants": 10.0,
    }
    return {**base, **changes}


def _e1(designed=None, paper=None):
    return {
        "E1": {
            "pitch0_deg": 85.0,
            "t_final_s": 80.0,
            "speed_ref_m_s": 0.5,
            "mode_2pct_time_at_bound_s": 6.0,
            "rate_bound_per_s": 0.6,
            "designed": designed or _gain_set(),
            "paper": paper or _gain_set(),
        }
    }


def _verdict(metrics, claim_id):
    return next(c["verdict"] for c in judge_all(metrics) if c["id"] == claim_id)


def test_only_claims_whose_experiments_ran_are_judged():
    judged = {c["id"] for c in judge_all(_e1())}
    assert judged == {r.id for r in claims.CLAIMS if r.needs == ("E1",)}
    assert judge_all({}) == []


def _found(loop, pitch):
    """One best design of the settling search (None when no design settled)."""
    if not math.isfinite(loop) and not math.isfinite(pitch):
        return None
    return {
        "theta_tilde_deg": 86.0,
        "kd": 1.0,
        "kw": 1.0,
        "loop_settling_s": loop,
        "pitch_settling_s": pitch,
    }


def _ss(loop, pitch):
    """SS metrics whose fastest loop design settles in ``loop`` s and fastest pitch in ``pitch``."""
    return {
        "SS": {
            "runs_total": 100,
            "theta_tilde_deg": [85.1, 89.0],
            "fastest": {"loop": _found(loop, math.nan), "pitch": _found(math.nan, pitch)},
        }
    }


@pytest.mark.parametrize(
    ("settle", "pitch_settle", "verdict"),
    [
        (CLAIM_SETTLING_S, 1.0, HOLDS),  # the threshold itself counts
        (CLAIM_SETTLING_S * 1.01, 1.0, PARTLY),  # only the pitch settles in time
        (CLAIM_SETTLING_S * 1.01, CLAIM_SETTLING_S * 1.01, FAILS),
        (math.nan, math.nan, FAILS),  # the search found nothing that settles
    ],
)
def test_e1_settling_rests_on_the_search(settle, pitch_settle, verdict):
    metrics = {**_e1(), **_ss(settle, pitch_settle)}
    assert _verdict(metrics, "e1_settles_within_10s") == verdict


def test_e1_stabilisation_fails_when_one_gain_set_falls():
    assert _verdict(_e1(), "e1_stabilises_from_85deg") == HOLDS
    slow = _gain_set(converged=False)
    assert _verdict(_e1(paper=slow), "e1_stabilises_from_85deg") == PARTLY
    fell = _gain_set(fell=True, converged=False, status="fell")
    assert _verdict(_e1(paper=fell), "e1_stabilises_from_85deg") == FAILS


@pytest.mark.parametrize(
    ("error", "peak", "verdict"),
    [
        (FINAL_SPEED_TOL * 1.1, 0.1, FAILS),
        (FINAL_SPEED_TOL * 0.9, 0.4, HOLDS),  # within 1x the 0.5 m/s reference
        (FINAL_SPEED_TOL * 0.9, 30.0, PARTLY),
    ],
)
def test_e1_speed_tracking(error, peak, verdict):
    both = _gain_set(final_speed_error_m_s=error, peak_speed_error_m_s=peak)
    assert _verdict(_e1(both, both), "e1_tracks_speed") == verdict


def _c1(ise_ratio, peak_ratio=0.5, energy_ratio=0.5, families=("bryson", "cheap_control")):
    """C1 metrics with every family matched at the same ratios."""
    row = {
        "matched": True,
        "ise_ratio_lfb_over_lqr": ise_ratio,
        "peak_torque_ratio_lfb_over_lqr": peak_ratio,
        "torque_energy_ratio_lfb_over_lqr": energy_ratio,
    }
    return {
        "C1": {
            "pitch0_deg": 30.0,
            "matching": {"target": 20.0, "residual": 0.01},
            "families": [{**row, "family": f} for f in families],
        }
    }


@pytest.mark.parametrize(
    ("ratio", "verdict"),
    [(ISE_MARGIN * 1.01, HOLDS), (ISE_MARGIN, FAILS), (1 / ISE_MARGIN / 1.01, FAILS)],
)
def test_c1_ise_ratio_against_its_margin(ratio, verdict):
    assert _verdict(_c1(ratio), "c1_lfb_higher_ise") == verdict


@pytest.mark.parametrize(
    ("peak", "energy", "verdict"),
    [(0.5, 0.5, HOLDS), (0.5, 1.5, FAILS), (1.5, 0.5, FAILS), (1.5, 1.5, FAILS)],
)
def test_c1_control_demand_needs_both_measures_below_the_lqr(peak, energy, verdict):
    assert _verdict(_c1(2.0, peak, energy), "c1_lfb_less_control_demand") == verdict


def test_c1_against_some_families_is_partly():
    metrics = _c1(2.0)
    metrics["C1"]["families"][1]["ise_ratio_lfb_over_lqr"] = 1.0
    assert _verdict(metrics, "c1_lfb_higher_ise") == PARTLY


def test_c1_without_a_matched_lqr_is_not_tested_never_does_not_hold():
    metrics = _c1(2.0)
    for row in metrics["C1"]["families"]:
        row["matched"] = False
    for claim in judge_all(metrics):
        if claim["id"].startswith("c1_"):
            assert claim["verdict"] == NOT_TESTED
            assert "no LQR could be matched" in claim["measured"]
            assert "not made" in claim["measured"]


def test_a_claim_of_a_failed_experiment_is_not_tested_with_the_reason():
    judged = judge_all({}, errors={"C1": "RuntimeError: matching diverged"})
    assert {c["id"] for c in judged} == {r.id for r in claims.CLAIMS if "C1" in r.needs}
    for claim in judged:
        assert claim["verdict"] == NOT_TESTED
        assert claim["measured"] == "experiment C1 failed: RuntimeError: matching diverged"


def test_metrics_a_rule_cannot_read_make_it_not_tested():
    metrics = _c1(2.0)
    del metrics["C1"]["families"][0]["ise_ratio_lfb_over_lqr"]
    claim = next(c for c in judge_all(metrics) if c["id"] == "c1_lfb_higher_ise")
    assert claim["verdict"] == NOT_TESTED
    assert "could not be judged" in claim["measured"]
    assert "ise_ratio_lfb_over_lqr" in claim["measured"]
