"""S: the certified stability region of the LFB law against the empirical region of
attraction, the printed constants' counterexample and the certified-tilt trade-off."""

from __future__ import annotations

import math

import matplotlib.colors as mcolors
import matplotlib.lines as mlines
import matplotlib.patches as mpatches
import numpy as np

from twr.analysis.claims import CLAIM_SETTLING_S
from twr.analysis.region import (
    Outcome,
    empirical_roa,
    level_set_grid,
    levels,
    search_printed_counterexample,
)
from twr.design import lqr_family, tradeoff_curve
from twr.experiments import ExperimentResult, register
from twr.experiments.common import lfb_controller, robot
from twr.experiments.sos_comparison import (
    certified_regions,
    certified_regions_caption,
    certified_regions_plot,
)
from twr.figures.plotting import subplots

#: The start of the trade-off's reference torque: the paper's second comparison (C2), deg.
TRADEOFF_REFERENCE_PITCH_DEG = 28.0


def _plot(result: ExperimentResult):
    m, a = result.metrics, result.arrays
    th, rt = a["theta_deg"], a["rate_deg_s"]
    figs = []
    fig, axes = subplots(1, 2, figsize=(13, 5))
    cmap = mcolors.ListedColormap(["#8fd18f", "#f3dd8a", "#e79595"])
    for ax, key, title in (
        (axes[0], "lfb", "LFB (designed gains)"),
        (axes[1], "lqr", "LQR baseline"),
    ):
        ax.pcolormesh(
            th, rt, a[f"outcome_{key}"].T, cmap=cmap, vmin=-0.5, vmax=2.5, shading="nearest"
        )
        r = m["roa"][key]
        ax.set_title(
            f"{title}: converged {r['converged_fraction']:.0%} "
            f"[{r['converged_fraction_ci95'][0]:.0%}, {r['converged_fraction_ci95'][1]:.0%}]"
        )
        ax.set_xlabel("initial pitch θ0 (deg)")
        ax.set_ylabel("initial pitch rate θ̇0 (deg/s)")
    lv = m["levels"]
    for ax in axes[:1]:
        ax.contour(
            a["ls_theta_deg"],
            a["ls_rate_deg_s"],
            a["ls_V1"].T,
            levels=[lv["omega1_level"]],
            colors="k",
            linewidths=1.6,
        )
        ax.contour(
            a["ls_theta_deg"],
            a["ls_rate_deg_s"],
            a["ls_V1"].T,
            levels=[lv["omega1_level_printed"]],
            colors="k",
            linestyles="--",
            linewidths=1.2,
        )
        for s in (-1, 1):
            ax.axvline(s * lv["theta_tilde_deg"], color="k", ls=":", lw=0.8)
        if "counterexample_state" in a:
            ce = a["counterexample_state"]
            ax.plot(math.degrees(ce[2]), math.degrees(ce[3]), "kx", ms=10, mew=2)
    handles = [mpatches.Patch(color=cmap(i), label=n) for i, n in enumerate(Outcome.NAMES)]
    handles += [
        mlines.Line2D([], [], color="k", label="Ω1, corrected level"),
        mlines.Line2D([], [], color="k", ls="--", label="Ω1, printed level"),
        mlines.Line2D(
            [], [], color="k", marker="x", ls="", label="printed-constant counterexample"
        ),
    ]
    axes[1].legend(handles=handles, fontsize="small", loc="upper right")
    fig.suptitle(
        f"S: certified region and empirical region of attraction at zero speed "
        f"({m['t_final_s']:g} s horizon)"
    )
    conf = m["roa"]["lfb"]["confusion"]
    figs.append(
        (
            "s_region.png",
            fig,
            "Each cell is one initial state (zero speed), coloured by its outcome. Inside the "
            "solid curve (corrected Ω1) every state must converge; the dashed curve is the "
            "printed level. Confusion (certified): "
            f"{conf['certified_converged']} converged, {conf['certified_in_transit']} in "
            f"transit, {conf['certified_failed']} failed; not certified: "
            f"{conf['not_certified_converged']} / {conf['not_certified_in_transit']} / "
            f"{conf['not_certified_failed']}.",
        )
    )
    if "ce_t" in a:
        fig, axes = subplots(1, 2, figsize=(12, 4.2))
        axes[0].plot(a["ce_t"], a["ce_pitch_deg"])
        for s in (-1, 1):
            axes[0].axhline(s * lv["theta_tilde_deg"], color="k", ls=":", lw=0.8)
        axes[0].set_xlabel("time t (s)")
        axes[0].set_ylabel("pitch θ (deg)")
        axes[1].plot(a["ce_t"], a["ce_V1"], label="V1")
        axes[1].axhline(lv["omega1_level"], color="k", label="corrected K")
        axes[1].axhline(lv["omega1_level_printed"], color="k", ls="--", label="printed K")
        axes[1].set_xlabel("time t (s)")
        axes[1].set_ylabel("V1 (dimensionless)")
        axes[1].legend(fontsize="small")
        fig.suptitle("S: a state certified by the printed constants that does not converge")
        ce = m["counterexample"]
        figs.append(
            (
                "s_counterexample.png",
                fig,
                f"Start θ = {ce['pitch_deg']:.2f}°, θ̇ = {ce['pitch_rate_deg_s']:.1f}°/s: V1 "
                "starts below the printed K but above the corrected one, and the pitch "
                f"reaches θ̃ ({ce['status']}).",
            )
        )
    fig, axes = subplots(1, 3, figsize=(13, 4.2))
    tt = a["tradeoff_theta_tilde_deg"]
    axes[0].semilogy(tt, a["tradeoff_rate_bound_per_s"], "o-", label="bound (designed gains)")
    axes[0].semilogy(tt, a["tradeoff_rate_paper_scaling_per_s"], "s--", label="paper scaling")
    axes[0].set_ylabel("slowest linear decay rate (1/s)")
    axes[1].semilogy(tt, a["tradeoff_settling_bound_s"], "o-")
    axes[1].axhline(
        CLAIM_SETTLING_S, color="r", ls=":", label=f"the paper's {CLAIM_SETTLING_S:g} s"
    )
    axes[1].set_ylabel("ln 50 / rate bound (s): one mode to 2 %, not a settling bound")
    axes[2].semilogy(tt, a["tradeoff_initial_torque_Nm"], "o-", label="LFB torque at θ̃ − 1°")
    axes[2].semilogy(tt, a["tradeoff_holding_torque_Nm"], "k:", label="holding torque at θ̃ − 1°")
    axes[2].semilogy(
        tt,
        a["tradeoff_reference_torque_Nm"],
        "s--",
        label=f"LFB torque at {m['tradeoff_reference_pitch_deg']:g}°",
    )
    axes[2].set_ylabel("torque at rest (N m)")
    for ax in axes:
        ax.set_xlabel("certified tilt θ̃ (deg)")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize="small")
    fig.suptitle("S: what a certified tilt costs (designed gains, Table I robot)")
    figs.append(
        (
            "s_tradeoff.png",
            fig,
            "A larger certified tilt forces slower linear modes (the s¹ coefficient of the "
            "closed-loop polynomial is gain-free) and more torque near the boundary.",
        )
    )
    if "plants" in m.get("sos", {}):
        figs.append(
            ("s_certified_regions.png", certified_regions_plot(m, a), certified_regions_caption(m))
        )
    return figs


@register("S", "Stability region: certified against converged", "Sec. III-A, eqs. 17-18", _plot)
def run(scenario: dict, quick: bool) -> ExperimentResult:
    params = robot(scenario)
    rn, gr, ce_s = scenario["run"], scenario["grid"], scenario["counterexample"]
    lfb = lfb_controller(params, scenario["lfb"]["theta_tilde_deg"], scenario["lfb"]["gains"])
    lqr = lqr_family(params)
    th = np.linspace(-gr["pitch_max_deg"], gr["pitch_max_deg"], gr["n_pitch"])
    rt = np.linspace(-gr["rate_max_deg_s"], gr["rate_max_deg_s"], gr["n_rate"])
    sim = dict(
        t_final=rn["t_final_s"],
        dt=rn["dt_s"],
        record_every=rn["record_every"],
        speed_ref=rn["speed_ref_m_s"],
    )
    roa = {
        "lfb": empirical_roa(params, lfb, th, rt, **sim),
        "lqr": empirical_roa(params, lqr, th, rt, **sim),
    }
    ls = level_set_grid(
        params,
        lfb,
        np.linspace(-89.5, 89.5, 361),
        np.linspace(-gr["rate_max_deg_s"], gr["rate_max_deg_s"], 241),
    )
    ce = search_printed_counterexample(
        params,
        lfb,
        n_samples=ce_s["n_samples"],
        t_final=ce_s["t_final_s"],
        seed=ce_s["seed"],
        dt=2e-3,
    )
    trade = tradeoff_curve(
        params,
        scenario["tradeoff"]["theta_tilde_deg"],
        reference_pitch_deg=TRADEOFF_REFERENCE_PITCH_DEG,
    )
    metrics = {
        "t_final_s": rn["t_final_s"],
        "levels": levels(params, lfb),
        "roa": {k: r.to_dict() for k, r in roa.items()},
        "counterexample": {
            k: v for k, v in ce.items() if isinstance(v, int | float | str) and k != "trajectory"
        },
        "tradeoff": {k: v.tolist() for k, v in trade.items()},
        "tradeoff_reference_pitch_deg": TRADEOFF_REFERENCE_PITCH_DEG,
    }
    arrays = {
        "theta_deg": th,
        "rate_deg_s": rt,
        "outcome_lfb": roa["lfb"].outcome,
        "outcome_lqr": roa["lqr"].outcome,
        "certified_lfb": roa["lfb"].certified,
        "ls_theta_deg": ls["theta_deg"],
        "ls_rate_deg_s": ls["rate_deg_s"],
        "ls_V1": ls["V1"],
    }
    arrays.update({f"tradeoff_{k}": v for k, v in trade.items()})
    metrics["sos"], sos_arrays = certified_regions(
        params,
        scenario["sos"],
        (th, rt),
        sim,
        {"paper": (lfb, roa)},  # S simulates the paper plant
    )
    arrays.update(sos_arrays)
    if ce["state"] is not None:
        st, tr = ce["state"], ce["trajectory"]
        metrics["counterexample"].update(
            {
                "pitch_deg": math.degrees(st[2]),
                "pitch_rate_deg_s": math.degrees(st[3]),
                "speed_m_s": float(st[1]),
                "certified_printed": bool(lfb.in_region(st, 0.0, "printed")),
                "certified_corrected": bool(lfb.in_region(st, 0.0)),
            }
        )
        arrays.update(
            {
                "counterexample_state": st,
                "ce_t": tr.t,
                "ce_pitch_deg": np.degrees(tr.theta),
                "ce_V1": tr.lyapunov,
            }
        )
    return ExperimentResult("S", metrics, arrays)
