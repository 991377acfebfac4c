"""T: wheel-torque limits. The static holding torque against tilt, the largest recoverable
initial pitch against the limit (a motor-sizing curve) for the LFB law and the baseline LQR,
and limited runs from 28 and 85 degrees."""

from __future__ import annotations

import math

import numpy as np

from twr.analysis.region import Outcome, classify
from twr.design import lqr_family
from twr.experiments import ExperimentResult, register
from twr.experiments.common import lfb_controller, rest_state, robot, traj_arrays, traj_metrics
from twr.experiments.comparisons import _max_recovered
from twr.experiments.figures import comparison_figure
from twr.figures.plotting import subplots
from twr.plants.model import holding_torque
from twr.sim.batching import Group, simulate_groups

CONTROLLERS = ("lfb", "lqr")


def _plot(result: ExperimentResult):
    m, a = result.metrics, result.arrays
    fig, axes = subplots(1, 2, figsize=(12.5, 4.6))
    ax = axes[0]
    ax.semilogy(a["tilt_deg"], a["holding_Nm"], "k-", label="static holding torque")
    for lim in m["limits_Nm"]:
        ax.axhline(lim, color="0.8", lw=0.6)
    ax.set_xlabel("tilt θ (deg)")
    ax.set_ylabel("torque (N m)")
    ax.set_title("torque to hold the body still at a tilt: (r(M+m) + I/r) g tan θ")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize="small")
    ax = axes[1]
    lims = np.array(m["limits_Nm"])
    ax.semilogx(lims, a["static_bound_deg"], "k:", label="static bound: holding torque = limit")
    for c, style in zip(CONTROLLERS, ("o-", "s--"), strict=True):
        ax.semilogx(lims, a[f"max_recovered_{c}_deg"], style, label=f"{m['names'][c]}: converged")
        ax.semilogx(
            lims,
            a[f"max_not_failed_{c}_deg"],
            style,
            alpha=0.35,
            label=f"{m['names'][c]}: did not fall",
        )
    ax.set_xlabel("wheel torque limit (N m)")
    ax.set_ylabel("largest initial pitch recovered (deg)")
    ax.set_title(f"motor sizing (from rest, {m['t_final_s']:g} s horizon)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize="small")
    figs = [
        (
            "t_motor_sizing.png",
            fig,
            f"Left: the holding torque grows like tan θ ({m['holding_torque_28deg_Nm']:.3g} N m "
            f"at 28°, {m['holding_torque_85deg_Nm']:.3g} N m at 85°). Right: the largest "
            "initial pitch each controller recovers from under a torque limit; no controller "
            "can beat the static bound for long.",
        )
    ]
    lim = m["limited_run_limit_Nm"]
    for p in m["limited_run_pitches_deg"]:
        tag = f"{p:g}".replace(".", "_")
        fig = comparison_figure(
            a,
            [f"lfb_{tag}", f"lqr_{tag}"],
            [m["names"]["lfb"], m["names"]["lqr"]],
            f"T: from {p:g}° with |T| ≤ {lim:g} N m",
            torque_limit=lim,
        )
        figs.append(
            (
                f"t_limited_{tag}deg.png",
                fig,
                f"Both controllers from {p:g}° with the torque clipped at {lim:g} N m "
                f"(dotted lines): {_outcome(m, 'lfb', tag)}; {_outcome(m, 'lqr', tag)}. The LFB "
                "guarantee assumes no limit.",
            )
        )
    return figs


def _outcome(m: dict, c: str, tag: str) -> str:
    """How the limited run of controller ``c`` ended, from its metrics."""
    r = m[f"limited_{c}_{tag}deg"]
    name = m["names"][c]
    if r["status"] != "completed":
        return f"{name} {r['status']} at {r['end_time_s']:.3g} s"
    t = r["loop_settling_time_s"]
    return f"{name} " + (f"settles in {t:.3g} s" if math.isfinite(t) else "does not settle")


@register(
    "T", "Torque limits and motor sizing", "beyond the paper, needed to judge Figs. 3-6", _plot
)
def run(scenario: dict, quick: bool) -> ExperimentResult:
    params = robot(scenario)
    rn, sw = scenario["run"], scenario["sweep"]
    lfb = lfb_controller(params, scenario["lfb"]["theta_tilde_deg"], scenario["lfb"]["gains"])
    lqr = lqr_family(params)
    ctrls = {"lfb": lfb, "lqr": lqr}
    sim = dict(
        t_final=rn["t_final_s"],
        dt=rn["dt_s"],
        record_every=rn["record_every"],
        speed_ref=rn["speed_ref_m_s"],
    )
    pitches = np.arange(sw["pitch_min_deg"], sw["pitch_max_deg"] + 1e-9, sw["pitch_step_deg"])
    starts = np.array([rest_state(p) for p in pitches])
    limits = sw["limits_Nm"]
    lim_run = rn["limited_run_limit_Nm"]
    limited_starts = np.array([rest_state(p) for p in rn["limited_run_pitches_deg"]])
    groups = [Group(ctrls[c], starts, torque_limit=L) for c in CONTROLLERS for L in limits]
    runs = simulate_groups(params, groups, **sim)
    # the runs drawn are recorded at every step: a run that falls within the first recording
    # interval still has a curve (its metrics are accumulated at every step either way)
    limited = [Group(ctrls[c], limited_starts, torque_limit=lim_run) for c in CONTROLLERS]
    runs += simulate_groups(params, limited, **{**sim, "record_every": 1})
    tilt = np.linspace(0.0, 89.0, 179)
    arrays = {"tilt_deg": tilt, "holding_Nm": holding_torque(params, np.radians(tilt))}
    lever = float(holding_torque(params, math.pi / 4))  # tan 45 deg = 1
    arrays["static_bound_deg"] = np.degrees(np.arctan(np.array(limits) / lever))
    metrics = {
        "limits_Nm": limits,
        "t_final_s": rn["t_final_s"],
        "names": {"lfb": "LFB (designed gains)", "lqr": "LQR baseline"},
        "holding_torque_28deg_Nm": float(holding_torque(params, math.radians(28))),
        "holding_torque_85deg_Nm": float(holding_torque(params, math.radians(85))),
        "limited_run_limit_Nm": lim_run,
        "limited_run_pitches_deg": rn["limited_run_pitches_deg"],
        "static_bound_deg": arrays["static_bound_deg"].tolist(),
    }
    k = 0
    for c in CONTROLLERS:
        rec, alive = [], []
        for _ in limits:
            out = classify(runs[k])
            rec.append(_max_recovered(pitches, out))
            alive.append(_max_recovered(pitches, np.where(out < Outcome.FAILED, 0, 1), 0))
            k += 1
        arrays[f"max_recovered_{c}_deg"] = np.array(rec)
        arrays[f"max_not_failed_{c}_deg"] = np.array(alive)
        metrics[f"max_recovered_{c}_deg"] = rec
        metrics[f"max_not_failed_{c}_deg"] = alive
    for c in CONTROLLERS:
        tr = runs[k]
        k += 1
        for j, p in enumerate(rn["limited_run_pitches_deg"]):
            tag = f"{p:g}".replace(".", "_")
            arrays.update(traj_arrays(tr[j], f"{c}_{tag}"))
            metrics[f"limited_{c}_{tag}deg"] = traj_metrics(tr[j])
    return ExperimentResult("T", metrics, arrays)
