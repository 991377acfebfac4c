"""PF: the LQR Pareto front (settling time against peak torque, ∫T² and pitch ISE) from C1's
start, with LFB designs placed on it (:mod:`twr.design.pareto`)."""

from __future__ import annotations

import math

import numpy as np

from twr.design import lqr_family
from twr.design.pareto import (
    FRONT_COSTS,
    front,
    log_steps,
    lqr_grid,
    place_on_front,
    refined_weights,
    run_metrics,
)
from twr.design.settling_search import SearchSettings, search_fastest_settling
from twr.experiments import ExperimentResult, register
from twr.experiments.common import lfb_controller, rest_state, robot
from twr.figures.plotting import subplots
from twr.sim.simulate import SimStatus, simulate_substepped


def _plot(result: ExperimentResult):
    m, a = result.metrics, result.arrays
    fig, axes = subplots(1, 3, figsize=(15, 4.6))
    s = a["lqr_loop_settling_s"]
    for ax, (key, label, unit) in zip(axes, FRONT_COSTS, strict=True):
        c = a[f"lqr_{key}"]
        refined = a.get("lqr_refined", np.zeros(len(s), dtype=bool))
        ax.plot(s[~refined], c[~refined], ".", color="0.6", label=f"LQR grid ({(~refined).sum()})")
        if refined.any():
            ax.plot(s[refined], c[refined], "+", color="0.45", ms=5,
                    label=f"LQRs added near the front ({refined.sum()})")  # fmt: skip
        idx = front(s, c)
        ax.step(s[idx], c[idx], "-", where="post", color="k", label="LQR front")
        for p in m["lfb_points"]:
            if math.isfinite(p["loop_settling_s"]):
                ax.plot(p["loop_settling_s"], p[key], "o", ms=7, label=p["label"])
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("loop 2 % settling time (s)")
        ax.set_ylabel(f"{label} ({unit})")
        ax.grid(True, which="both", alpha=0.3)
    axes[0].legend(fontsize="x-small")
    fig.suptitle(f"PF: LQR front from {m['pitch0_deg']:g}° at rest, LFB designs placed on it")
    rows = [
        f"{p['label']}: "
        + ", ".join(f"{lab} {p['placement'][k]['position']}" for k, lab, _ in FRONT_COSTS)
        for p in m["lfb_points"]
    ]
    caption = (
        "Beyond the front = less of that cost than every LQR of the grid that settles as fast; "
        "inside = some LQR settles as fast for less. " + "; ".join(rows) + "."
    )
    return [("pf_pareto_front.png", fig, caption)]


@register("PF", "LQR Pareto front with the LFB on it", "Sec. IV (less control demand)", _plot)
def run(scenario: dict, quick: bool) -> ExperimentResult:
    params = robot(scenario)
    rn, gr, lf = scenario["run"], scenario["grid"], scenario["lfb"]
    x0 = rest_state(rn["pitch0_deg"])
    sim = dict(params=params, initial_state=x0, t_final=rn["t_final_s"], dt=rn["dt_s"])
    lqrs = lqr_grid(params, gr["q_speed"], gr["q_rate"], gr["r"])
    n_grid = len(lqrs)
    trajs = _lqr_runs(lqrs, sim)
    rows = [run_metrics(tr) for tr in trajs]
    # the front between grid points: its members' neighbours at half the grid's spacing, then
    # half that, ... (a coarse grid drew a front that a finer one moves)
    steps = log_steps(gr["q_speed"], gr["q_rate"], gr["r"])
    for k in range(scenario["refine"]["rounds"]):
        weights = [tuple(c.weights[w] for w in WEIGHTS) for c in lqrs]
        s = [r["loop_settling_s"] for r in rows]
        members = set()
        for key, _, _ in FRONT_COSTS:
            members.update(front(s, [r[key] for r in rows]).tolist())
        step = tuple(d / 2**k for d in steps)
        new = refined_weights([weights[i] for i in sorted(members)], step, weights)
        added = [lqr_family(params, q_speed=a, q_rate=b, r=c) for a, b, c in new]
        lqrs += added
        new_trajs = _lqr_runs(added, sim)
        trajs += new_trajs
        rows += [run_metrics(tr) for tr in new_trajs]
    arrays = {f"lqr_{k}": np.array([r[k] for r in rows]) for k in rows[0]}
    arrays["lqr_substeps"] = np.array([tr.meta["substeps"] for tr in trajs])
    arrays["lqr_weights"] = np.array([[c.weights[k] for k in WEIGHTS] for c in lqrs])
    arrays["lqr_refined"] = np.arange(len(lqrs)) >= n_grid
    ctrls = [
        (f"LFB designed, θ̃ = {t:g}°", lfb_controller(params, t, "designed"))
        for t in lf["designs_theta_tilde_deg"]
    ]
    settings = SearchSettings(pitch0_deg=rn["pitch0_deg"], speed_ref_m_s=0.0, **scenario["search"])
    tt = lf["search_theta_tilde_deg"]
    found = search_fastest_settling(params, tt, settings, "loop")
    from twr.controllers.lfb import LFBController, LFBGains

    gains = LFBGains(k1=found["k1"], kd=found["kd"], kv=1.0, kw=found["kw"])
    ctrls.append((f"LFB fastest found, θ̃ = {tt:g}°", LFBController(params, gains)))
    points = []
    for label, c in ctrls:
        tr = simulate_substepped(controller=c, engine="c", **sim)
        p = {"label": label, **run_metrics(tr), "substeps": tr.meta["substeps"]}
        p["gains"] = {k: getattr(c.gains, k) for k in ("k1", "kd", "kv", "kw")}
        p["placement"] = {
            k: place_on_front(
                arrays["lqr_loop_settling_s"], arrays[f"lqr_{k}"], p["loop_settling_s"], p[k]
            )
            for k, _, _ in FRONT_COSTS
        }
        points.append(p)
    s = arrays["lqr_loop_settling_s"]
    metrics = {
        "pitch0_deg": rn["pitch0_deg"],
        "n_lqr": len(lqrs),
        "n_lqr_grid": n_grid,
        # weights added around the front, each round at half the spacing of the one before
        "n_lqr_refined": len(lqrs) - n_grid,
        "refine_rounds": scenario["refine"]["rounds"],
        "n_lqr_settled": int(np.isfinite(s).sum()),
        # weights integrated at a finer step than dt_s, and any still unstable at the finest
        "n_lqr_substepped": int((arrays["lqr_substeps"] > 1).sum()),
        "n_lqr_numerical": int(sum(tr.status == SimStatus.NUMERICAL for tr in trajs)),
        "grid": {k: list(v) for k, v in gr.items()},
        "lfb_points": points,
        "depends_on": "the weight grid and its refinement around the front (q_pitch = 1e4), "
        "the start (rest at "
        f"{rn['pitch0_deg']:g}°, zero reference), the {rn['t_final_s']:g} s horizon and "
        "the 2 % loop settling band",
    }
    for k, _, _ in FRONT_COSTS:
        idx = front(s, arrays[f"lqr_{k}"])
        metrics[f"front_{k}"] = [[float(s[i]), float(arrays[f"lqr_{k}"][i])] for i in idx]
    return ExperimentResult("PF", metrics, arrays)


#: The weights of an LQR of the grid, in the order of its axes.
WEIGHTS = ("q_speed", "q_rate", "r")


def _lqr_runs(lqrs, sim) -> list:
    """Each LQR's run; a weight whose loop RK4 cannot integrate at dt runs at a finer step
    (it would "fall")."""
    return [simulate_substepped(controller=c, engine="c", **sim) for c in lqrs]
