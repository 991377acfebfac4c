"""SS: the fastest certified settling from 85 degrees that a numerical search finds, for each
certified tilt (:mod:`twr.design.settling_search`); beside it the slowest-rate bound on the
modes."""

from __future__ import annotations

import math

import numpy as np

from twr.analysis.claims import CLAIM_SETTLING_S
from twr.design import settling_lower_bound, slowest_rate_bound
from twr.design.settling_search import (
    QUANTITIES,
    SearchSettings,
    search_fastest_settling,
    settling_text,
)
from twr.experiments import ExperimentResult, register
from twr.experiments.common import robot
from twr.figures.plotting import subplots


def _best(rows: list[dict], key: str) -> dict | None:
    """The fastest of the results whose settling time was measured (not cut by the horizon)."""
    cut = key.replace("_s", "_cut")
    ok = [r for r in rows if math.isfinite(r[key]) and not r.get(cut, False)]
    return min(ok, key=lambda r: r[key]) if ok else None


def _plot(result: ExperimentResult):
    m = result.metrics
    fig, ax = subplots(figsize=(8, 4.6))
    tt = np.array(m["theta_tilde_deg"])
    for q, key, style, label in (
        ("pitch", "pitch_settling_s", "o-", "pitch, gains searched for the pitch"),
        ("loop", "loop_settling_s", "s-", "whole loop, gains searched for the loop"),
    ):
        y = np.array([r[key] for r in m["best"][q]])
        ok = np.isfinite(y)
        (line,) = ax.plot(tt[ok], y[ok], style, label=label)
        if (~ok).any():
            top = m["search"][f"t_final_{q}_s"]
            ax.plot(
                tt[~ok],
                np.full((~ok).sum(), top),
                "x",
                ms=9,
                color=line.get_color(),
                label=f"{q}: not settled within {top:g} s",
            )
    ax.plot(
        tt,
        m["mode_2pct_time_at_bound_s"],
        ":",
        color="0.4",
        label="ln 50 / rate bound (one mode at the bound; not a settling bound)",
    )
    ax.axhline(
        CLAIM_SETTLING_S, color="r", lw=0.8, ls="--", label=f"the paper's {CLAIM_SETTLING_S:g} s"
    )
    ax.set_xlabel("certified tilt θ̃ (deg)")
    ax.set_ylabel("best 2 % settling time found (s)")
    ax.set_title(
        f"SS: fastest certified settling from {m['search']['pitch0_deg']:g}° found by search"
    )
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize="small")
    bp, bl = m["fastest"]["pitch"], m["fastest"]["loop"]
    cut = [
        f"{r['theta_tilde_deg']:g}° {q}: {settling_text(r, q)}"
        for q in QUANTITIES
        for r in m["best"][q]
        if r[f"{q}_settling_cut"]
    ]
    caption = (
        f"Differential evolution over kd, kw (kv = 1) per θ̃, {m['runs_total']} runs in all: a "
        "search, not a proof. Fastest pitch settling found "
        + (f"{settling_text(bp, 'pitch')} (θ̃ = {bp['theta_tilde_deg']:g}°)" if bp else "none")
        + ", fastest whole-loop settling "
        + (f"{settling_text(bl, 'loop')} (θ̃ = {bl['theta_tilde_deg']:g}°)" if bl else "none")
        + (f"; {bl['evidence']}" if bl else "")
        + ("; cut by the horizon: " + ", ".join(cut) if cut else "")
        + "."
    )
    return [("ss_settling_search.png", fig, caption)]


@register("SS", "Fastest certified settling, searched", "Sec. IV, Fig. 3 (10 s claim)", _plot)
def run(scenario: dict, quick: bool) -> ExperimentResult:
    params = robot(scenario)
    sc = dict(scenario["search"])
    tilts = sc.pop("theta_tilde_deg")
    settings = SearchSettings(**{k: tuple(v) if isinstance(v, list) else v for k, v in sc.items()})
    best = {
        q: [search_fastest_settling(params, tt, settings, q) for tt in tilts] for q in QUANTITIES
    }
    from twr.controllers.lfb import k1_for_theta_tilde

    rates = [slowest_rate_bound(params, k1_for_theta_tilde(math.radians(t))) for t in tilts]
    metrics = {
        "method": "scipy.optimize.differential_evolution over (log10 kd, log10 kw), kv = 1, "
        "designed gains seeded; C engine; a search, not a proof",
        "search": {**sc, "theta_tilde_deg": list(tilts)},
        "theta_tilde_deg": list(tilts),
        "rate_bound_per_s": rates,
        "mode_2pct_time_at_bound_s": [settling_lower_bound(r) for r in rates],
        "best": best,
        "fastest": {
            "pitch": _best(best["pitch"], "pitch_settling_s"),
            "loop": _best(best["loop"], "loop_settling_s"),
        },
        "runs_total": int(sum(r["runs"] for q in QUANTITIES for r in best[q])),
    }
    return ExperimentResult("SS", metrics, {"theta_tilde_deg": np.array(tilts)})
