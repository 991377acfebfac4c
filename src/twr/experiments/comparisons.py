"""C1, C2, C3: the paper's three comparisons of the LFB law with a linear controller, each
after an automated matching (:mod:`twr.design.matching`)."""

from __future__ import annotations

import math

import numpy as np

from twr.analysis.margins import controller_margins
from twr.analysis.region import CONVERGENCE_BALL, Outcome, classify
from twr.design import lqr_family
from twr.design.matching import match_initial_torque, match_polynomial
from twr.experiments import ExperimentResult, register
from twr.experiments.common import (
    gains_dict,
    lfb_controller,
    rest_state,
    robot,
    traj_arrays,
    traj_metrics,
)
from twr.experiments.families import c1_families, c1_match, c3_families
from twr.experiments.figures import comparison_figure, info_panel, pair_rows
from twr.figures.plotting import subplots
from twr.sim.batching import Group, simulate_groups
from twr.util.serialise import value_text

# --- C1 -----------------------------------------------------------------------------------


def _plot_c1(result: ExperimentResult):
    m = result.metrics
    mt = m["matching"]
    fig = comparison_figure(
        result.arrays,
        ["lfb", "lqr"],
        ["LFB (designed gains)", f"LQR, q_speed = {mt['value']:.3g}"],
        f"C1: same settling time from {m['pitch0_deg']:g}° "
        f"({mt['target']:.1f} s vs {mt['achieved']:.1f} s)",
    )
    lf, lq = m["lfb"], m["lqr"]
    info_panel(
        fig,
        [
            f"matched: {mt['quantity']}",
            f"target {mt['target']:.2f} s, achieved {mt['achieved']:.2f} s",
            f"residual {mt['residual']:+.2f} s (tolerance {mt['tolerance']:.2f} s)",
            "",
            *pair_rows(
                lf,
                lq,
                [
                    ("peak |T| (N m)", "peak_torque_Nm", ".0f", 1),
                    ("∫T² (kN² m² s)", "torque_energy_N2m2s", ".3g", 1e-6),
                    ("ISE (rad² s)", "ise_pitch_rad2s", ".3g", 1),
                    ("pitch settle (s)", "settling_time_pitch_s", ".1f", 1),
                    ("speed settle (s)", "settling_time_speed_s", ".1f", 1),
                    ("peak speed (m/s)", "peak_speed_m_s", ".1f", 1),
                ],
                width=18,
                col=10,
            ),
        ],
        fontsize=8.5,
    )
    caption = (
        f"The LQR is tuned ({mt['parameter']} = {mt['value']:.3g}, bracketing root finding) so "
        f"that both loops settle at the same time from {m['pitch0_deg']:g}° "
        f"({value_text(mt['target'], '.1f', 'settling', ' s')}; LQR "
        f"{value_text(mt['achieved'], '.1f', 'settling', ' s')}). LFB/LQR: peak torque "
        f"{value_text(m.get('peak_torque_ratio_lfb_over_lqr'), '.2f')}, ∫T² "
        f"{value_text(m.get('torque_energy_ratio_lfb_over_lqr'), '.2f')}, pitch ISE "
        f"{value_text(m.get('ise_ratio_lfb_over_lqr'), '.2f')} (accumulated at every step)."
    )
    return [("c1_same_settling_time.png", fig, caption)]


@register("C1", "Same settling time, from 85°", "Fig. 4 (text: first comparison)", _plot_c1)
def run_c1(scenario: dict, quick: bool) -> ExperimentResult:
    params = robot(scenario)
    run = scenario["run"]
    lfb = lfb_controller(params, scenario["lfb"]["theta_tilde_deg"], scenario["lfb"]["gains"])
    mc = scenario["matching"]
    match = c1_match(params, lfb, scenario, mc["parameter"], mc["bounds"])
    tl, tq = match.details["traj_lfb"], match.details["traj_lqr"]
    metrics = {
        "pitch0_deg": run["pitch0_deg"],
        "matching": match.to_dict(),
        "lfb": {**traj_metrics(tl), **gains_dict(params, lfb)},
    }
    arrays = {
        **traj_arrays(tl, "lfb"),
        "candidates": match.details["candidates"],
        "differences_s": match.details["differences"],
    }
    if tq is not None:
        metrics["lqr"] = {**traj_metrics(tq), **gains_dict(params, match.controller)}
        arrays.update(traj_arrays(tq, "lqr"))
        lf, lq = metrics["lfb"], metrics["lqr"]
        metrics["peak_torque_ratio_lfb_over_lqr"] = lf["peak_torque_Nm"] / lq["peak_torque_Nm"]
        metrics["torque_energy_ratio_lfb_over_lqr"] = (
            lf["torque_energy_N2m2s"] / lq["torque_energy_N2m2s"]
        )
        metrics["ise_ratio_lfb_over_lqr"] = lf["ise_pitch_rad2s"] / lq["ise_pitch_rad2s"]
        metrics["lfb"]["margins"] = controller_margins(params, lfb)
        metrics["lqr"]["margins"] = controller_margins(params, match.controller)
    metrics["families"] = c1_families(params, lfb, scenario, match)
    return ExperimentResult("C1", metrics, arrays)


# --- C2 -----------------------------------------------------------------------------------


def _plot_c2(result: ExperimentResult):

    m, a = result.metrics, result.arrays
    figs = []
    for gs in ("designed", "paper"):
        fig = comparison_figure(
            a,
            [f"lfb_{gs}", f"lin_{gs}"],
            [f"LFB ({gs} gains)", "linear, same polynomial"],
            f"C2: same closed-loop polynomial, from {m['pitch0_deg']:g}° ({gs} LFB gains)",
        )
        g = m[gs]
        info_panel(
            fig,
            [
                "linearised poles (1/s):",
                *[f"  {p}" for p in g["poles"]],
                f"polynomial residual {g['matching']['residual']:.1e}",
                f"numeric LFB linearisation residual {g['matching']['lfb_numeric_residual']:.1e}",
                f"linear gain K = {', '.join(f'{k:.3g}' for k in g['matching']['gain_K'])}",
                f"LFB from {m['pitch0_deg']:g}°: {g['lfb']['status']}, final pitch "
                f"{g['lfb']['final_pitch_error_deg']:.2f}°",
                f"linear from {m['pitch0_deg']:g}°: {g['linear']['status']}, final pitch "
                f"{g['linear']['final_pitch_error_deg']:.2f}°",
                f"largest pitch recovered: LFB {g['lfb_max_recovered_deg']:.0f}°, "
                f"linear {g['linear_max_recovered_deg']:.0f}°",
            ],
            fontsize=8,
        )
        figs.append(
            (
                f"c2_same_polynomial_{gs}.png",
                fig,
                f"Same linearised closed loop ({gs} LFB gains), both started from "
                f"{m['pitch0_deg']:g}°. Near the upright the two loops are identical; "
                "the differences are the nonlinear ones.",
            )
        )
    fig, ax = subplots(figsize=(8, 4.2))
    pitches = a["sweep_pitch_deg"]
    for key, label, style in (
        ("lfb_designed", "LFB designed", "o-"),
        ("lin_designed", "linear, same polynomial as LFB designed", "s--"),
        ("lfb_paper", "LFB paper scaling", "^-"),
        ("lin_paper", "linear, same polynomial as LFB paper", "v--"),
    ):
        ax.plot(pitches, a[f"sweep_{key}"], style, ms=4, label=label)
    ax.set_yticks([0, 1, 2], Outcome.NAMES)
    ax.set_xlabel("initial pitch θ0 (deg), from rest")
    ax.set_ylabel("outcome at the horizon")
    ax.set_title(
        f"C2: which initial pitches each controller recovers from ({m['t_final_s']:g} s horizon)"
    )
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize="small")
    figs.append(
        (
            "c2_recovery_sweep.png",
            fig,
            f"Outcome against initial pitch ({m['definitions']['recovered']}; in transit: did "
            "not fall but not yet there; failed: fell or reached the LFB singularity at θ̃).",
        )
    )
    return figs


def _max_recovered(pitches, outcome, code=Outcome.CONVERGED):
    """Largest pitch such that it and every smaller grid pitch reached ``code`` (0 if none)."""
    best = 0.0
    for p, o in zip(pitches, outcome, strict=True):
        if o != code:
            break
        best = float(p)
    return best


@register(
    "C2", "Same closed-loop polynomial, from 28°", "Fig. 5 (text: second comparison)", _plot_c2
)
def run_c2(scenario: dict, quick: bool) -> ExperimentResult:
    params = robot(scenario)
    run, sw = scenario["run"], scenario["sweep"]
    tt = scenario["lfb"]["theta_tilde_deg"]
    pitches = np.arange(sw["pitch_min_deg"], sw["pitch_max_deg"] + 1e-9, sw["pitch_step_deg"])
    starts = np.concatenate([[run["pitch0_deg"]], pitches])
    lfbs, matches = {}, {}
    for gs in ("designed", "paper"):
        lfbs[gs] = lfb_controller(params, tt, gs)
        matches[gs] = match_polynomial(params, lfbs[gs])
    # The 28 degree run and the sweep, for both LFBs and their linear twins (one batch
    # without the C engine).
    n = len(starts)
    states = np.array([rest_state(p) for p in starts])
    groups = [
        Group(lfbs["designed"], states),
        Group(lfbs["paper"], states),
        Group(matches["designed"].controller, states),
        Group(matches["paper"].controller, states),
        Group(lqr_family(params), states),
    ]
    runs = simulate_groups(
        params,
        groups,
        t_final=run["t_final_s"],
        dt=run["dt_s"],
        record_every=run["record_every"],
        speed_ref=run["speed_ref_m_s"],
    )
    outcome = np.concatenate([classify(tr) for tr in runs])
    blocks = {"lfb_designed": 0, "lfb_paper": 1, "lin_designed": 2, "lin_paper": 3, "lqr": 4}
    metrics = {
        "pitch0_deg": run["pitch0_deg"],
        "t_final_s": run["t_final_s"],
        "definitions": {
            "recovered": "converged: inside |θ| < {pitch_deg:g}°, |θ̇| < {pitch_rate_deg_s:g}°/s, "
            "|ẋ| < {speed_m_s:g} m/s at the horizon".format(**CONVERGENCE_BALL),
            "did not fall": "not failed: no fall, no LFB singularity, finite to the horizon",
            "max_*_deg": "largest grid pitch such that it and every smaller one did so",
        },
    }
    arrays = {"sweep_pitch_deg": pitches}
    for key, b in blocks.items():
        arrays[f"sweep_{key}"] = outcome[b * n + 1 : (b + 1) * n]
        arrays.update(traj_arrays(runs[b][0], key))
    for gs in ("designed", "paper"):
        mt = matches[gs]
        b_l, b_n = blocks[f"lfb_{gs}"], blocks[f"lin_{gs}"]
        lfb_m = traj_metrics(runs[b_l][0])
        lin_m = traj_metrics(runs[b_n][0])
        lfb_m["outcome"] = Outcome.NAMES[outcome[b_l * n]]
        lin_m["outcome"] = Outcome.NAMES[outcome[b_n * n]]
        metrics[gs] = {
            "matching": mt.to_dict(),
            "poles": [f"{p.real:+.4f}{p.imag:+.4f}j" for p in mt.details["poles"]],
            "lfb_gains": gains_dict(params, lfbs[gs]),
            "lfb": lfb_m,
            "linear": lin_m,
            "lfb_max_recovered_deg": _max_recovered(pitches, arrays[f"sweep_lfb_{gs}"]),
            "linear_max_recovered_deg": _max_recovered(pitches, arrays[f"sweep_lin_{gs}"]),
            "lfb_max_not_failed_deg": _max_recovered(
                pitches, np.where(arrays[f"sweep_lfb_{gs}"] < Outcome.FAILED, 0, 1), 0
            ),
            "linear_max_not_failed_deg": _max_recovered(
                pitches, np.where(arrays[f"sweep_lin_{gs}"] < Outcome.FAILED, 0, 1), 0
            ),
        }
    lqr_sweep = arrays["sweep_lqr"]
    metrics["lqr_baseline"] = {
        "max_recovered_deg": _max_recovered(pitches, lqr_sweep),
        "max_not_failed_deg": _max_recovered(
            pitches, np.where(lqr_sweep < Outcome.FAILED, 0, 1), 0
        ),
        "margins": controller_margins(params, lqr_family(params)),
    }
    for gs in ("designed", "paper"):
        metrics[gs]["linear_law"] = _linear_law(params, lfbs[gs], matches[gs].controller)
    return ExperimentResult("C2", metrics, arrays)


def _linear_law(params, lfb, placed) -> dict:
    """The linear law with the LFB's polynomial: for a controllable single-input plant the
    polynomial fixes the gain, so it is the LFB's own linearisation (``max_relative_gain_
    difference`` from it); its margins; and whether it is an LQR for some weights (Kalman:
    iff min |1 + L(jw)| >= 1)."""
    m = controller_margins(params, placed)
    K_lfb = np.array(controller_margins(params, lfb)["linear_gain_K"])
    return {
        "max_relative_gain_difference_from_lfb_linearisation": float(
            np.max(np.abs(placed.K - K_lfb) / np.abs(K_lfb))
        ),
        "margins": m,
        "is_lqr_for_some_weights": bool(m["min_return_difference"] >= 1.0 - 1e-9),
        "gain_reduction_that_destabilises_pct": float(
            100.0 * (1.0 - 10.0 ** (m["lower_gain_margin_db"] / 20.0))
        ),
    }


# --- C3 -----------------------------------------------------------------------------------


def _plot_c3(result: ExperimentResult):
    m = result.metrics
    mt = m["matching"]
    fig = comparison_figure(
        result.arrays,
        ["lfb", "lqr"],
        [f"LFB (designed, θ̃ = {m['lfb']['theta_tilde_deg']:g}°)", f"LQR, r = {mt['value']:.3g}"],
        f"C3: same initial torque from {m['pitch0_deg']:g}° ({mt['target']:.0f} N m)",
    )
    lf, lq = m["lfb"], m["lqr"]
    info_panel(
        fig,
        [
            f"matched: {mt['quantity']}",
            f"target {mt['target']:.1f} N m, residual {mt['residual']:+.1e} N m",
            "",
            *pair_rows(
                lf,
                lq,
                [
                    ("torque variation (N m)", "torque_total_variation_Nm", ".0f", 1),
                    ("torque oscillations", "torque_oscillations", "d", 1),
                    ("pitch oscillations", "pitch_oscillations", "d", 1),
                    ("pitch overshoot (%)", "overshoot_pitch_pct", ".1f", 1),
                    ("loop settle (s)", "loop_settling_time_s", ".1f", 1),
                    ("status", "status", "", 1),
                ],
            ),
        ],
        fontsize=8.5,
    )
    caption = (
        "Both laws demand the same torque at t = 0 (Brent's method on the LQR torque "
        "weight). See how each law's torque falls from that value and whether pitch and "
        "torque oscillate."
    )
    return [("c3_same_initial_torque.png", fig, caption)]


@register("C3", "Same initial torque, from 86°", "Fig. 6 (text: third comparison)", _plot_c3)
def run_c3(scenario: dict, quick: bool) -> ExperimentResult:
    params = robot(scenario)
    run = scenario["run"]
    lfb = lfb_controller(params, scenario["lfb"]["theta_tilde_deg"], scenario["lfb"]["gains"])
    theta0 = math.radians(run["pitch0_deg"])
    match = match_initial_torque(
        params, lfb, theta0=theta0, parameter=scenario["matching"]["parameter"]
    )
    x0 = rest_state(run["pitch0_deg"])
    runs = simulate_groups(
        params,
        [Group(lfb, x0), Group(match.controller, x0)],
        t_final=run["t_final_s"],
        dt=run["dt_s"],
        record_every=run["record_every"],
        speed_ref=run["speed_ref_m_s"],
    )
    traj = [runs[0][0], runs[1][0]]
    metrics = {
        "pitch0_deg": run["pitch0_deg"],
        "matching": match.to_dict(),
        "lfb": {**traj_metrics(traj[0]), **gains_dict(params, lfb)},
        "lqr": {**traj_metrics(traj[1]), **gains_dict(params, match.controller)},
    }
    metrics["lfb"]["margins"] = controller_margins(params, lfb)
    metrics["lqr"]["margins"] = controller_margins(params, match.controller)
    metrics["families"] = c3_families(params, lfb, scenario)
    metrics["simulated_initial_torque_difference_Nm"] = (
        metrics["lfb"]["initial_torque_Nm"] - metrics["lqr"]["initial_torque_Nm"]
    )
    arrays = {**traj_arrays(traj[0], "lfb"), **traj_arrays(traj[1], "lqr")}
    return ExperimentResult("C3", metrics, arrays)
