"""The functions that judge the paper's claims from the measured metrics (:mod:`twr.analysis.claims`
holds the rules table that names them), and the thresholds they use.

Each ``judge(metrics) -> (measured, verdict)`` reads ``metrics[name]`` of the experiments its
rule needs and returns the sentence of numbers behind the verdict.
"""

from __future__ import annotations

import math

from twr.util.serialise import value_text

__all__ = [
    "VERDICTS",
    "NOT_TESTED",
    "verdict_over_families",
    "FINAL_PITCH_TOL_DEG",
    "FINAL_SPEED_TOL",
    "CLAIM_SETTLING_S",
    "SMOOTH_SPEED_FACTOR",
    "ISE_MARGIN",
    "SMOOTHER_RATIO",
    "OSCILLATING_COUNT",
]

#: "not tested": the comparison could not be made (a matching found no partner, an experiment
#: failed); the measured text says why. It is never counted as "does not hold".
VERDICTS = ("holds", "partly", "does not hold", "not tested")
HOLDS, PARTLY, FAILS, NOT_TESTED = VERDICTS

#: E1: converged means |pitch| below this (deg) and |speed error| below FINAL_SPEED_TOL at the end.
FINAL_PITCH_TOL_DEG = 1.0
#: E1: final speed error counted as no steady-state error, m/s.
FINAL_SPEED_TOL = 0.05
#: E1: the paper's settling horizon, s.
CLAIM_SETTLING_S = 10.0
#: E1: "smooth" tracking allows the speed to leave the reference by at most this multiple of it.
SMOOTH_SPEED_FACTOR = 1.0
#: C1: the ISE ratio LFB / LQR above which "higher ISE" holds, below 1 / it, it does not.
ISE_MARGIN = 1.05
#: C3: the torque total variation ratio LFB / LQR below which the LFB torque is smoother.
SMOOTHER_RATIO = 0.9
#: C3: sign changes (pitch + torque) from which a response counts as oscillating.
OSCILLATING_COUNT = 3


def _settling(x) -> str:
    """A settling time as text: "12.3 s" or "not settled"."""
    return value_text(x, ".3g", "settling", " s")


def _finite(x):
    return x is not None and isinstance(x, int | float) and math.isfinite(x)


def _e1_stabilises(m):
    e = m["E1"]
    d, p = e["designed"], e["paper"]

    def part(name, x):
        return (
            f"{name} {x['status']}, "
            + (
                f"converged at {x['convergence_time_s']:.0f} s"
                if x["converged"]
                else "not converged"
            )
            + f" (judged over {x['convergence_horizon_s']:.0f} s = "
            f"{x['convergence_horizon_time_constants']:g} time constants of its slowest mode, "
            f"{x['slowest_rate_per_s']:.4f} /s)"
        )

    measured = f"from {e['pitch0_deg']:g}°: " + "; ".join(
        (part("designed gains", d), part("paper scaling", p))
    )
    if d["fell"] or p["fell"]:
        return measured, FAILS
    if d["converged"] and p["converged"]:
        return measured, HOLDS
    return measured, PARTLY


def _e1_settles(m):
    e, ss = m["E1"], m["SS"]
    d = e["designed"]
    bp, bl = ss["fastest"]["pitch"], ss["fastest"]["loop"]

    def found(b, key, other):
        if not b:
            return "none settled"
        return (
            f"{b[key]:.1f} s at θ̃ = {b['theta_tilde_deg']:g}° (kd = {b['kd']:.3g}, "
            f"kw = {b['kw']:.3g}, kv = 1; its {other} settling "
            f"{_settling(b[other + '_settling_s'])})"
        )

    measured = (
        f"search ({ss['runs_total']} runs of differential evolution over kd, kw for θ̃ in "
        f"{min(ss['theta_tilde_deg']):g}–{max(ss['theta_tilde_deg']):g}°; a search, not a "
        f"proof; {bl.get('evidence', 'no evidence recorded') if bl else 'no loop settled'}): "
        "fastest loop settling "
        f"{found(bl, 'loop_settling_s', 'pitch')}; fastest pitch "
        f"settling {found(bp, 'pitch_settling_s', 'loop')}. E1's designed gains: loop "
        f"{_settling(d['loop_settling_time_s'])}. For θ̃ = {d['theta_tilde_deg']:g}° the slowest "
        f"linear mode decays at most at {e['rate_bound_per_s']:.3f} /s (a bound on that mode, "
        "not on the settling of a signal)"
    )
    if bl and bl["loop_settling_s"] <= CLAIM_SETTLING_S:
        return measured, HOLDS
    if bp and bp["pitch_settling_s"] <= CLAIM_SETTLING_S:
        return measured, PARTLY
    return measured, FAILS


def _e1_tracks(m):
    e = m["E1"]
    ref = e["speed_ref_m_s"]
    best = min((e["designed"], e["paper"]), key=lambda x: abs(x["final_speed_error_m_s"]))
    err, peak = abs(best["final_speed_error_m_s"]), best["peak_speed_error_m_s"]
    measured = (
        f"reference {ref:g} m/s: final speed error {err:.3g} m/s, but the speed leaves the "
        f"reference by up to {peak:.1f} m/s (peak speed {best['peak_speed_m_s']:.1f} m/s) "
        f"- best of both gain sets"
    )
    if err > FINAL_SPEED_TOL:
        return measured, FAILS
    return measured, HOLDS if peak <= SMOOTH_SPEED_FACTOR * max(ref, 1e-9) else PARTLY


def verdict_over_families(rows: list[dict], holds) -> tuple[str, int]:
    """How a claim fares against each matched family (``holds(row) -> bool``): the text
    (naming the families it holds against and those that could not be matched) and the index
    in :data:`VERDICTS` (0 every: holds, 1 some: partly, 2 none: does not hold, 3 no family
    could be matched: not tested)."""
    ok = [r for r in rows if r.get("matched")]
    if not ok:
        return "no LQR could be matched in any family, so the comparison was not made", 3
    yes = [r["family"] for r in ok if holds(r)]
    if ok and len(yes) == len(ok):
        text, k = "holds against every matched family", 0
    elif yes:
        text, k = f"holds against some families ({', '.join(yes)})", 1
    else:
        text, k = "holds against no family", 2
    missing = [r["family"] for r in rows if not r.get("matched")]
    if missing:
        text += f"; not matched: {', '.join(missing)}"
    return text, k


def _over_families(rows, holds) -> tuple[str, str]:
    text, k = verdict_over_families(rows, holds)
    return text, VERDICTS[k]


def _c1_rows(m, key, label):
    rows = [r for r in m["C1"]["families"] if r.get("matched")]
    return f"LFB/LQR {label}: " + ", ".join(f"{r['family']} {r[key]:.2f}" for r in rows)


def _c1_demand(m):
    c = m["C1"]
    text, verdict = _over_families(
        c["families"],
        lambda r: (
            r["peak_torque_ratio_lfb_over_lqr"] < 1 and r["torque_energy_ratio_lfb_over_lqr"] < 1
        ),
    )
    measured = (
        f"same {c['matching']['target']:.1f} s loop settling from {c['pitch0_deg']:g}°: "
        f"{_c1_rows(m, 'peak_torque_ratio_lfb_over_lqr', 'peak torque')}; "
        f"{_c1_rows(m, 'torque_energy_ratio_lfb_over_lqr', '∫T²')}: {text}"
    )
    return measured, verdict


def _c1_ise(m):
    text, verdict = _over_families(
        m["C1"]["families"], lambda r: r["ise_ratio_lfb_over_lqr"] > ISE_MARGIN
    )
    return f"{_c1_rows(m, 'ise_ratio_lfb_over_lqr', 'pitch ISE')}: {text}", verdict


def _c2_linear_fails(m):
    c = m["C2"]
    parts, hits = [], 0
    for gs in ("designed", "paper"):
        g, law = c[gs], c[gs]["linear_law"]
        mg = law["margins"]
        hits += g["linear"]["outcome"] == "failed" and g["lfb"]["outcome"] != "failed"
        parts.append(
            f"{gs} gains: LFB {g['lfb']['outcome']}, linear twin {g['linear']['outcome']}; "
            f"recovered up to LFB {g['lfb_max_recovered_deg']:g}° / twin "
            f"{g['linear_max_recovered_deg']:g}°, did not fall up to "
            f"{g['lfb_max_not_failed_deg']:g}° / {g['linear_max_not_failed_deg']:g}°; the twin is "
            f"the LFB's own linearisation (gains within "
            f"{law['max_relative_gain_difference_from_lfb_linearisation']:.0e}), no LQR for any "
            f"weights (min |1+L| = {mg['min_return_difference']:.3g} < 1), gain margin "
            f"{mg['gain_margin_db']:.3g} dB (a {law['gain_reduction_that_destabilises_pct']:.2g} % "
            f"gain cut destabilises), phase margin {mg['phase_margin_deg']:.2g}°, delay margin "
            f"{1e3 * mg['delay_margin_s']:.3g} ms"
        )
    b = c["lqr_baseline"]
    parts.append(
        f"baseline LQR: recovered up to {b['max_recovered_deg']:g}°, did not fall up to "
        f"{b['max_not_failed_deg']:g}° (phase margin {b['margins']['phase_margin_deg']:.0f}°)"
    )
    measured = f"from {c['pitch0_deg']:g}°: " + "; ".join(parts)
    return measured, (FAILS, PARTLY, HOLDS)[hits]


def _c3_table(c, key, fmt="d"):
    lf = c["families"][0]["lfb"][key]
    return f"LFB {lf:{fmt}} vs " + ", ".join(
        f"{r['family']} {r['lqr'][key]:{fmt}}" for r in c["families"]
    )


def _c3_smoother(m):
    c = m["C3"]

    def holds(r):
        lf, lq = r["lfb"], r["lqr"]
        ratio = lf["torque_total_variation_Nm"] / lq["torque_total_variation_Nm"]
        return ratio < SMOOTHER_RATIO and lf["torque_oscillations"] <= lq["torque_oscillations"]

    text, verdict = _over_families(c["families"], holds)
    fell = [r["family"] for r in c["families"] if r["lqr"]["status"] != "completed"]
    measured = (
        f"same {c['matching']['target']:.0f} N m at t = 0: torque total variation "
        f"{_c3_table(c, 'torque_total_variation_Nm', '.0f')} N m; torque sign changes "
        f"{_c3_table(c, 'torque_oscillations')}; LQR fell: {', '.join(fell) or 'none'}: {text}"
    )
    return measured, verdict


def _c3_oscillates(m):
    c = m["C3"]

    def count(x):
        return x["pitch_oscillations"] + x["torque_oscillations"]

    text, verdict = _over_families(
        c["families"],
        lambda r: count(r["lqr"]) >= OSCILLATING_COUNT and count(r["lqr"]) > count(r["lfb"]),
    )
    lf = c["families"][0]["lfb"]
    measured = (
        f"sign changes of pitch + torque: LFB {count(lf)} vs "
        + ", ".join(f"{r['family']} {count(r['lqr'])}" for r in c["families"])
        + f": {text}"
    )
    return measured, verdict


def _robust(param):
    def judge(m):
        r = m["R"]["sweeps"][param]
        measured = (
            f"{r['label']} over {r['range']}: locally stable for "
            f"{r['locally_stable_fraction']:.0%} "
            f"of {r['n_plants']} plants (slowest closed-loop rate {r['min_rate_per_s']:.3g} /s); "
            f"from {', '.join(f'{p:g}°' for p in m['R']['pitches_deg'])}: "
            f"{r['not_failed_fraction']:.0%} did not fall, {r['converged_fraction']:.0%} "
            f"converged within {m['R']['t_final_s']:g} s"
        )
        tilts = m["R"].get("tilt_sweep", [])
        robust = [row["theta_tilde_deg"] for row in tilts if row["stable_fraction_of_range"] == 1]
        if param == "M" and tilts:
            measured += (
                f"; designs certifying θ̃ ≤ {max(robust):g}° stay stable over the whole range"
                if robust
                else "; no design of the tilt sweep stays stable over the whole range"
            )
            lost = [
                f"θ̃ = {row['theta_tilde_deg']:g}° at {row['max_stable_mass_kg']:.1f} kg"
                for row in tilts
                if _finite(row.get("max_stable_mass_kg")) and row.get("max_stable_mass_rtol")
            ]
            if lost:
                measured += "; local stability lost (bisection to 0.1 %): " + ", ".join(lost)
        if r["locally_stable_fraction"] == 1.0 and r["not_failed_fraction"] == 1.0:
            return measured, HOLDS
        return measured, PARTLY if r["not_failed_fraction"] >= 0.5 else FAILS

    return judge


def _region(m):
    s = m["S"]
    lfb = s["roa"]["lfb"]
    ce = s["counterexample"]
    measured = (
        f"θ̃ = {s['levels']['theta_tilde_deg']:.1f}°; corrected Ω1 certifies "
        f"{lfb['certified_fraction']:.0%} of the grid, of which {lfb['certified_failed']} failed "
        f"(max V1 rise {lfb['max_v1_increase_certified']:.1e}); the printed constants "
        f"(level ×{s['levels']['printed_over_corrected']:.3f}) certify states of which "
        f"{ce['n_failed']}/{ce['n_sampled']} sampled fail"
    )
    if lfb["certified_failed"] > 0:
        return measured, FAILS
    return measured, HOLDS if ce["n_failed"] == 0 else PARTLY


def _region_lqr_computable(m):
    """The comparative reading of the computable region: the LFB's is computable and the
    baseline LQR's is not. It does not hold once an SOS certificate of the LQR is verified
    (exact Gram check and sampling) on every plant of S; partly on some."""
    sos = m["S"]["sos"]
    if "plants" not in sos:
        return f"the LQR's region was not certified: {sos.get('skipped', 'no SOS result')}", (
            NOT_TESTED
        )
    parts, verified = [], []
    for plant, p in sos["plants"].items():
        lqr, lfb = p["lqr"], p["lfb"]
        ok = bool(lqr["verified"]) and lqr["certified_failed"] == 0
        verified.append(ok)
        parts.append(
            f"{plant} plant: LQR SOS set {'verified' if ok else 'not verified'}, rest tilt "
            f"{lqr['certified_tilt_deg']:.1f}°, {lqr['certified_fraction_of_empirical']:.0%} of "
            f"its empirical region ({lqr['solve_time_s']:.1f} s); LFB Ω1 rest tilt "
            f"{lfb['certified_tilt_deg']:.1f}°, {lfb['certified_fraction_of_empirical']:.0%} of "
            "its empirical region"
        )
    measured = "; ".join(parts)
    if all(verified):
        return measured, FAILS
    return measured, PARTLY if any(verified) else HOLDS
