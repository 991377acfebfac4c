"""The verdict on "the LFB's region is computable, the LQR's is not" follows the SOS
certificates of experiment S, plant by plant."""

import pytest

from twr.analysis.claims import VERDICTS, judge_all

HOLDS, PARTLY, FAILS, NOT_TESTED = VERDICTS


def _plant(verified: bool, failed: int = 0):
    return {
        "lqr": {
            "verified": verified,
            "certified_failed": failed,
            "certified_tilt_deg": 28.4,
            "certified_fraction_of_empirical": 0.4,
            "solve_time_s": 10.0,
        },
        "lfb": {"certified_tilt_deg": 86.0, "certified_fraction_of_empirical": 0.9},
    }


def _verdict(sos):
    s = {
        "levels": {"theta_tilde_deg": 86.0, "printed_over_corrected": 2.1},
        "roa": {"lfb": {"certified_fraction": 0.3, "certified_failed": 0,
                        "max_v1_increase_certified": 0.0}},
        "counterexample": {"n_failed": 1, "n_sampled": 10},
        "sos": sos,
    }  # fmt: skip
    rows = {c["id"]: c for c in judge_all({"S": s})}
    return rows["region_lqr_not_computable"]


@pytest.mark.parametrize(
    "plants, verdict",
    [
        ({"paper": _plant(True), "reaction": _plant(True)}, FAILS),
        ({"paper": _plant(True), "reaction": _plant(False)}, PARTLY),
        ({"paper": _plant(False), "reaction": _plant(False)}, HOLDS),
        # A certified grid state that fails: that certificate does not count.
        ({"paper": _plant(True, failed=1), "reaction": _plant(True)}, PARTLY),
    ],
)
def test_the_verdict_follows_the_certificates(plants, verdict):
    row = _verdict({"plants": plants, "solve_time_s": 20.0})
    assert row["verdict"] == verdict
    assert "paper plant" in row["measured"] and "28.4°" in row["measured"]


def test_no_sos_result_is_not_tested():
    row = _verdict({"skipped": "cvxpy is not installed"})
    assert row["verdict"] == NOT_TESTED and "cvxpy" in row["measured"]
