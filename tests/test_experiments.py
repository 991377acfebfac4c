"""Every experiment runs alone in quick mode, produces its metrics and figures, and caches."""

import math
import re

import matplotlib.pyplot as plt
import numpy as np
import pytest
from matplotlib.text import Text

import twr
from tolerances import SAME_FORMULA, TRIPLE_ROOT
from twr.experiments import ORDER, cache_key, get, load_scenario, run_experiment

EXPECTED = {
    "E1": ["designed", "paper", "rate_bound_per_s", "mode_2pct_time_at_bound_s"],
    "SS": ["best", "fastest", "rate_bound_per_s", "method"],
    "C1": ["matching", "lfb", "lqr", "ise_ratio_lfb_over_lqr", "families"],
    "C2": ["designed", "paper"],
    "C3": ["matching", "lfb", "lqr", "families"],
    "PF": ["lfb_points", "front_peak_torque_Nm", "front_torque_energy_N2m2s", "n_lqr"],
    "R": ["sweeps", "grid", "tilt_sweep"],
    "T": ["max_recovered_lfb_deg", "max_recovered_lqr_deg", "holding_torque_85deg_Nm"],
    "S": ["levels", "roa", "counterexample", "tradeoff", "sos"],
    "N": ["max_tolerated_delay_ms", "noise", "delay_ms"],
    "M": ["starts_deg", "85", "86", "28", "lfb_reaction_gains"],
    "F": ["mu", "engines", "paper_starts", "bound_reaction_largest_start_deg"],
    "H": ["plant", "supply_voltages_V", "motor_view", "estimators", "stall_current_A"],
    "A": ["leaderboard", "lfb_standing", "success_rule", "score_rule", "arenas", "size"],
}


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    out = tmp_path_factory.mktemp("exp")
    return out, {name: run_experiment(name, quick=True, out=out) for name in ORDER}


@pytest.mark.parametrize("name", ORDER)
def test_experiment_runs_in_quick_mode_and_has_its_metrics(results, name):
    _, res = results
    r = res[name]
    for key in EXPECTED[name]:
        assert key in r.metrics, f"{name} lacks metric {key}"
    figs = get(name).plot(r)
    assert figs
    for fname, fig, caption in figs:
        assert fname.endswith(".png") and caption
        for ax in fig.axes:
            if ax.axison and ax.has_data() and ax.get_label() != "<colorbar>":
                assert ax.get_xlabel() and ax.get_ylabel(), f"{name}/{fname}: unlabelled axes"
        # every caption and annotation is built from metrics: a missing value reads "none"
        # or "not settled", never nan
        texts = [caption] + [t.get_text() for t in fig.findobj(Text)]
        assert not [t for t in texts if re.search(r"\bnan\b", t, re.I)], f"{name}/{fname}"
        plt.close(fig)


def test_a_run_that_falls_at_once_has_a_curve_and_its_metrics(results):
    """T's limited runs from 85 degrees fall within the first recording interval of the sweep;
    they are drawn from every step and measured over the span they lived."""
    _, res = results
    m, a = res["T"].metrics, res["T"].arrays
    for c in ("lfb", "lqr"):
        run = m[f"limited_{c}_85deg"]
        assert run["status"] == "fell" and run["end_time_s"] < 1.0
        assert np.isfinite(a[f"{c}_85_pitch_deg"]).sum() > 10
        assert run["ise_pitch_rad2s"] > 0 and run["torque_energy_N2m2s"] > 0
        assert run["peak_speed_m_s"] > 0


def test_matchings_of_the_comparisons_reach_their_targets(results):
    _, res = results
    assert res["C1"].metrics["matching"]["matched"]
    assert res["C3"].metrics["matching"]["matched"]
    for gs in ("designed", "paper"):
        assert res["C2"].metrics[gs]["matching"]["matched"]


def test_e1_reports_the_slow_certified_design(results):
    """The central finding: with theta_tilde = 86 deg the paper's scaling has a mode near
    0.008 /s and no gains beat the bound, so 2 % settling needs more than 10 s."""
    m = results[1]["E1"].metrics
    assert m["paper"]["slowest_rate_per_s"] < 0.01
    assert m["designed"]["slowest_rate_per_s"] == pytest.approx(
        m["rate_bound_per_s"], rel=TRIPLE_ROOT
    )
    assert m["mode_2pct_time_at_bound_s"] > 10.0
    # convergence is judged over 10 time constants of the slowest mode, so the paper's slow
    # scaling (a mode near 0.008 /s) does converge, after several hundred seconds
    for gs in ("designed", "paper"):
        assert m[gs]["convergence_horizon_s"] >= 5 / m[gs]["slowest_rate_per_s"] - 1e-9
        assert m[gs]["converged"], gs
    assert m["paper"]["convergence_time_s"] > 100.0
    assert m["designed"]["initial_torque_Nm"] > 2000.0
    assert math.isfinite(m["designed"]["peak_speed_m_s"])


def test_mass_robustness_shrinks_as_the_certified_tilt_grows(results):
    """The tilt sweep of R: the design for 30 degrees keeps the whole 50-100 kg range locally
    stable, the one certifying the paper's 85 degree start (86) none of it."""
    _, res = results
    rows = {row["theta_tilde_deg"]: row for row in res["R"].metrics["tilt_sweep"]}
    assert rows[30.0]["stable_fraction_of_range"] == 1.0
    assert rows[86.0]["stable_fraction_of_range"] == 0.0
    fractions = [rows[t]["stable_fraction_of_range"] for t in sorted(rows)]
    assert fractions == sorted(fractions, reverse=True)


def test_rerun_reuses_the_cache_and_a_changed_scenario_does_not(results):
    out, res = results
    again = run_experiment("C3", quick=True, out=out)
    assert again.meta["cached"] and again.meta["key"] == res["C3"].meta["key"]
    assert again.metrics["matching"]["target"] == res["C3"].metrics["matching"]["target"]
    # a cached result draws the same figures (NaN metrics survive the JSON round trip)
    for _fname, fig, _caption in get("E1").plot(run_experiment("E1", quick=True, out=out)):
        plt.close(fig)
    scenario = load_scenario("C3", quick=True)
    changed = {**scenario, "run": {**scenario["run"], "pitch0_deg": 80.0}}
    assert cache_key("C3", changed, True) != cache_key("C3", scenario, True)
    assert cache_key("C3", scenario, False) != cache_key("C3", scenario, True)


def test_unknown_experiment_is_a_value_error():
    with pytest.raises(ValueError, match=r"experiment must be one of E1 \(upright-and-speed"):
        get("Z9")


def test_each_experiment_is_listed_once_and_found_by_id_or_name():
    """One catalogue: ids and names unique, each registered, each found by its id in any case
    and by its name, and the command line runs one by its name."""
    from twr.experiments import CATALOGUE, EXPERIMENTS, NAMES, ORDER, experiment_id

    ids = [i for i, _, _ in CATALOGUE]
    names = [n for _, n, _ in CATALOGUE]
    assert len(set(ids)) == len(ids) == len(set(names)) == len(EXPERIMENTS) == len(ORDER)
    for ident, name in NAMES.items():
        assert experiment_id(ident.lower()) == experiment_id(name) == ident
        assert get(name) is EXPERIMENTS[ident]
    with pytest.raises(ValueError, match="model-mismatch"):
        experiment_id("model mismatch")


def test_m_the_papers_certificate_breaks_on_the_reaction_plant(results):
    """Along the paper's law, its V1 never rises on the plant it was derived for and rises
    on the reaction plant: there the certificate proves nothing."""
    m = results[1]["M"].metrics
    for start in ("85", "86", "28"):
        own, other = m[start]["lfb_paper@paper"], m[start]["lfb_paper@reaction"]
        assert own["certified_at_start"] and own["max_V1_step_rise_rel"] <= 1e-9
        assert own["max_V1_over_start"] == 1.0
        assert other["max_V1_step_rise_rel"] > 1e-3 and other["max_V1_over_start"] > 1.0
        assert m[start]["lfb_reaction@reaction"]["max_V1_step_rise_rel"] <= 1e-9


def test_m_no_run_needs_less_friction_than_the_bound(results):
    m = results[1]["M"].metrics
    for start in ("85", "86", "28"):
        for key, row in m[start].items():
            if key == "mu_lower_bound" or row["status"] != "completed" or row["lifted_off"]:
                continue  # a lift-off voids the no-slip model (its demand is inf)
            plant = key.split("@")[1]
            assert row["peak_friction_demand"] >= m[start]["mu_lower_bound"][plant] * (1 - 1e-9)


def test_f_paper_plant_never_turns_back_past_the_friction_bound(results):
    """On the paper's plant the body never feels the motor, so the bound holds slip or not:
    no law turns back from a start whose bound exceeds mu."""
    m = results[1]["F"].metrics
    bound = m["bound_paper_largest_start_deg"]
    for engine in m["engines"]:
        found = m[f"lfb_paper@paper_{engine}_largest_start_deg"]
        assert all(f <= b for f, b in zip(found, bound, strict=True)), (engine, found, bound)


def test_f_bisection_and_the_bound_inverse():
    from twr import preset
    from twr.experiments.friction import bound_largest_start, largest_start
    from twr.hardware.contact import mu_lower_bound

    assert largest_start(lambda d: d <= 37.3, 88.0, 20) == pytest.approx(37.3, abs=88 / 2**20)
    assert largest_start(lambda d: True, 88.0, 5) == 88.0
    p = preset("paper")
    for plant in ("paper", "reaction"):
        deg = bound_largest_start(p, plant, 0.5)
        assert mu_lower_bound(p, math.radians(deg), plant) == pytest.approx(0.5, rel=1e-9)


def test_f_search_from_a_guess_gives_the_bisections_answer_in_fewer_runs():
    from twr.experiments.friction import largest_start

    calls = []
    for threshold in (0.0, 0.5, 1.4, 20.0, 37.3, 60.9, 86.7, 87.9):
        calls.clear()

        def recovers(d, t=threshold):
            calls.append(d)
            return d <= t

        want = largest_start(recovers, 88.0, 6)
        bisection_runs = len(calls)
        for guess in (0.0, threshold, threshold + 1.0, threshold - 2.0, 88.0):
            calls.clear()
            assert largest_start(recovers, 88.0, 6, guess) == want, (threshold, guess)
            if guess == threshold:
                assert len(calls) <= 3 < bisection_runs


def test_the_hobby_robot_recovers_more_with_more_volts_within_its_current(results):
    """H, through the motors: a larger supply voltage never recovers less (the same law, a
    wider torque-speed envelope), no motor's current exceeds min(V/R, limit) (the driver's
    clip; the motor model computes it), the motors never beat ideal torque for an LFB design
    (whose singularity bounds it), and the Kalman filter keeps every start upright."""
    m = results[1]["H"].metrics
    assert m["plant"] == "reaction"
    volts = m["supply_voltages_V"]
    assert volts == sorted(volts) and len(volts) >= 2
    for key, row in m["motor_view"].items():
        tilts = row["largest_tilt_deg"]
        assert tilts == sorted(tilts), key
        assert tilts[-1] > 0, key
        for cur, stall in zip(row["worst_current_A"], m["stall_current_A"], strict=True):
            assert not cur > stall * (1 + SAME_FORMULA), key
            assert stall <= m["current_limit_A"]
        if key.startswith("lfb_"):
            certified = m["gains"][key]["theta_tilde_deg"]
            assert max(tilts) <= row["ideal_largest_tilt_deg"] < certified, key
    assert all(m["estimators"]["kalman"]["recovered"])


def test_oscillation_counts_read_every_step_or_refuse():
    """The counts come from a record of every integration step: a record every 10 steps is
    refused by name, and an every-step record is counted whole."""
    from twr.experiments.common import oscillations, traj_metrics

    params = twr.preset("paper")
    run = dict(params=params, controller=twr.LQRController.lqr(params),
               initial_state=[0, 0, math.radians(20), 0], t_final=4.0, dt=0.002)  # fmt: skip
    with pytest.raises(ValueError, match="every integration step; this run was recorded every 10"):
        traj_metrics(twr.simulate(**run, record_every=10))
    fine = twr.simulate(**run, record_every=1)
    m = traj_metrics(fine)
    torque = fine.torque[np.isfinite(fine.torque)]
    assert m["torque_oscillations"] == oscillations(torque, 0.02 * np.max(np.abs(torque)))
    assert m["pitch_oscillations"] == oscillations(np.degrees(fine.theta), 0.5)
