"""The certified region is sound, the printed constants are not, and the statistics are right."""

import math

import numpy as np
import pytest
from scipy.stats import binomtest

from tolerances import V1_INCREASE, WILSON_VS_SCIPY
from twr import LFBController, preset, simulate
from twr.analysis.region import (
    Outcome,
    classify,
    confusion_matrix,
    empirical_roa,
    max_lyapunov_increase,
    search_printed_counterexample,
    wilson_interval,
)
from twr.design import design_lfb, paper_scaling_gains
from twr.sim.simulate import SimStatus

PARAMS = preset("paper")


def _certified_samples(ctrl, n, rng, speed_ref):
    """Uniform samples of a box around Omega_1, kept where the corrected constants certify."""
    out = []
    while sum(len(o) for o in out) < n:
        st = np.column_stack(
            [
                np.zeros(4 * n),
                speed_ref + rng.uniform(-3.0, 3.0, 4 * n),
                rng.uniform(-ctrl.theta_tilde, ctrl.theta_tilde, 4 * n),
                rng.uniform(-4.0, 4.0, 4 * n),
            ]
        )
        out.append(st[ctrl.in_region(st, speed_ref)])
    return np.concatenate(out)[:n]


@pytest.mark.parametrize(
    "theta_tilde_deg, gain_set", [(86.0, "designed"), (60.0, "paper"), (30.0, "designed")]
)
def test_certified_region_is_sound_on_every_sampled_point(theta_tilde_deg, gain_set):
    """Every sampled state of the corrected Omega_1 neither falls nor reaches the
    singularity, and V1 never rises along it (a certified failure would be a bug)."""
    tt = math.radians(theta_tilde_deg)
    gains = design_lfb(PARAMS, tt) if gain_set == "designed" else paper_scaling_gains(PARAMS, tt)
    ctrl = LFBController(PARAMS, gains)
    rng = np.random.default_rng(7)
    speed_ref = 0.5
    states = _certified_samples(ctrl, 150, rng, speed_ref)
    traj = simulate(
        params=PARAMS,
        controller=ctrl,
        initial_state=states,
        t_final=8.0,
        dt=2e-3,
        record_every=5,
        speed_ref=speed_ref,
    )
    assert np.all(np.asarray(traj.status) == SimStatus.COMPLETED)
    assert np.nanmax(np.abs(traj.theta)) < ctrl.theta_tilde
    assert max_lyapunov_increase(traj) <= V1_INCREASE


def test_printed_constants_certify_a_state_that_fails():
    ctrl = LFBController(PARAMS, design_lfb(PARAMS, math.radians(86)))
    ce = search_printed_counterexample(PARAMS, ctrl, n_samples=80, t_final=6.0, dt=2e-3, seed=3)
    assert ce["n_failed"] >= 1
    st = ce["state"]
    assert ctrl.in_region(st, constants="printed") and not ctrl.in_region(st)
    assert ce["trajectory"].status in (SimStatus.FELL, SimStatus.SINGULAR)


@pytest.mark.parametrize("k, n", [(0, 10), (3, 10), (10, 10), (57, 400), (1, 3)])
def test_wilson_interval_matches_scipy(k, n):
    ci = binomtest(k, n).proportion_ci(confidence_level=0.95, method="wilson")
    lo, hi = wilson_interval(k, n)
    assert lo == pytest.approx(ci.low, abs=WILSON_VS_SCIPY) and hi == pytest.approx(
        ci.high, abs=WILSON_VS_SCIPY
    )
    assert lo <= k / n <= hi


def test_empirical_roa_confusion_matrix_counts_every_state():
    ctrl = LFBController(PARAMS, design_lfb(PARAMS, math.radians(60)))
    roa = empirical_roa(
        PARAMS,
        ctrl,
        np.linspace(-80, 80, 9),
        np.linspace(-60, 60, 5),
        t_final=4.0,
        dt=4e-3,
        record_every=25,
    )
    conf = roa.confusion
    assert sum(conf.values()) == roa.outcome.size == 45
    assert conf["certified_failed"] == 0
    # beyond theta_tilde the law is singular: those starts fail
    assert np.all(roa.outcome[np.abs(roa.theta_deg) > 60.0] == Outcome.FAILED)
    assert confusion_matrix(roa.certified, roa.outcome) == conf


def test_classify_separates_converged_transit_and_failed():
    ctrl = LFBController(PARAMS, design_lfb(PARAMS, math.radians(60)))
    states = np.array(
        [[0, 0, math.radians(0.5), 0], [0, 0, math.radians(40), 0], [0, 0, math.radians(70), 0]],
        dtype=float,
    )
    traj = simulate(params=PARAMS, controller=ctrl, initial_state=states, t_final=1.0, dt=2e-3)
    assert classify(traj).tolist() == [Outcome.CONVERGED, Outcome.TRANSIT, Outcome.FAILED]


def test_the_reaction_plants_region_is_sound_on_its_plant_and_drawn():
    """The re-derived law's Omega_1, simulated on the reaction plant: no certified start fails
    and V1 never rises along a certified run; the same law on the paper's plant is another
    loop (a different outcome somewhere on the grid)."""
    from twr.controllers.lfb_reaction import LFBReactionController, design_lfb_reaction
    from twr.figures.region_plot import region_figure

    ctrl = LFBReactionController(PARAMS, design_lfb_reaction(PARAMS, math.radians(89.0)))
    grid = dict(t_final=4.0, dt=2e-3, record_every=10)
    theta, rate = np.linspace(-88, 88, 12), np.linspace(-300, 300, 7)
    roa = empirical_roa(PARAMS, ctrl, theta, rate, plant="reaction", **grid)
    assert roa.confusion["certified_failed"] == 0 and roa.confusion["certified_converged"] > 20
    assert roa.max_v1_increase_certified <= V1_INCREASE
    other = empirical_roa(PARAMS, ctrl, theta, rate, **grid)  # the paper's plant
    assert (other.outcome != roa.outcome).any()
    fig = region_figure(ctrl, roa=roa)
    labels = [h.get_label() for h in fig.axes[0].get_legend().legend_handles]
    assert not any("printed" in label for label in labels)
    assert any("certified tilt" in label for label in labels)
