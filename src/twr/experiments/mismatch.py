"""M: model mismatch. The paper's LFB law on the reaction plant (the real robot, whose motor
pushes back on the body), the law re-derived for that plant, and an LQR designed on each
plant, from the paper's starting tilts (85°, 86°, 28°): which recover, with what torque and
friction, and whether the paper's certificate still means anything there."""

from __future__ import annotations

import math

import numpy as np

from twr.controllers import LFBController, LQRController
from twr.controllers.lfb_reaction import LFBReactionController, design_lfb_reaction
from twr.design import LQR_BASE_WEIGHTS, design_lfb
from twr.experiments import ExperimentResult, register
from twr.experiments.common import rest_state, robot, traj_metrics
from twr.figures.plotting import subplots
from twr.hardware.contact import mu_lower_bound
from twr.sim.simulate import simulate

#: (key, label, law, plant it runs on): the law designed for one plant, run on one plant.
RUNS = (
    ("lfb_paper@paper", "paper's LFB on the paper plant", "lfb_paper", "paper"),
    ("lfb_paper@reaction", "paper's LFB on the reaction plant", "lfb_paper", "reaction"),
    ("lfb_reaction@reaction", "re-derived LFB on the reaction plant", "lfb_reaction", "reaction"),
    ("lqr_paper@paper", "LQR (paper plant) on the paper plant", "lqr_paper", "paper"),
    ("lqr_paper@reaction", "LQR (paper plant) on the reaction plant", "lqr_paper", "reaction"),
    ("lqr_reaction@reaction", "LQR (reaction plant) on it", "lqr_reaction", "reaction"),
)
#: A run recovers when it completes upright: |final pitch| below this, degrees.
RECOVERED_PITCH_DEG = 2.0


def _laws(params, scenario) -> dict:
    w = LQR_BASE_WEIGHTS
    q, r = (w["q_speed"], w["q_pitch"], w["q_rate"]), w["r"]
    paper_tt = math.radians(scenario["lfb"]["theta_tilde_deg"])
    reaction_tt = math.radians(scenario["lfb"]["reaction_theta_tilde_deg"])
    return {
        "lfb_paper": LFBController(params, design_lfb(params, paper_tt)),
        "lfb_reaction": LFBReactionController(params, design_lfb_reaction(params, reaction_tt)),
        "lqr_paper": LQRController.lqr(params, q=q, r=r),
        "lqr_reaction": LQRController.lqr(params, q=q, r=r, plant="reaction"),
    }


def _one(params, ctrl, plant, pitch0, run_) -> tuple[dict, object]:
    x0 = rest_state(pitch0)
    traj = simulate(
        params=params, controller=ctrl, initial_state=x0, t_final=run_["t_final_s"],
        dt=run_["dt_s"], record_every=run_["record_every"], plant=plant,
    )  # fmt: skip
    # the contact metrics (peak_friction_demand, min_normal_force_N, lifted_off,
    # liftoff_time_s) and V's extrema come from every integration step (twr.sim.stepmetrics)
    m = traj_metrics(traj)
    m["recovered"] = bool(
        traj.status == 0 and abs(m["final_pitch_error_deg"]) < RECOVERED_PITCH_DEG
    )
    if hasattr(ctrl, "in_region"):  # the LFB laws carry a certificate
        v_start = float(ctrl.lyapunov(x0))
        m["certified_at_start"] = bool(ctrl.in_region(x0))
        m["V1_start"] = v_start
        m["max_V1_over_start"] = m["lyapunov_max_ratio"]
        m["max_V1_step_rise_rel"] = m["lyapunov_max_rise"] / v_start
    return m, traj


def run(scenario: dict, quick: bool) -> ExperimentResult:
    params = robot(scenario, plants=("paper", "reaction"))
    run_ = scenario["run"]
    laws = _laws(params, scenario)
    metrics = {"starts_deg": list(run_["pitch0_deg"]), "t_final_s": run_["t_final_s"]}
    arrays = {}
    for pitch0 in run_["pitch0_deg"]:
        row = {
            "mu_lower_bound": {
                p: mu_lower_bound(params, math.radians(pitch0), p) for p in ("paper", "reaction")
            }
        }
        for key, _, law, plant in RUNS:
            m, traj = _one(params, laws[law], plant, pitch0, run_)
            row[key] = m
            arrays[f"{key}_{pitch0:g}_t"] = traj.t
            arrays[f"{key}_{pitch0:g}_theta"] = traj.theta
            arrays[f"{key}_{pitch0:g}_torque"] = traj.torque
        metrics[f"{pitch0:g}"] = row
    for law, ctrl in laws.items():
        metrics[f"{law}_gains"] = ctrl.describe()
    return ExperimentResult("M", metrics, arrays)


def plot(result: ExperimentResult):
    """Pitch of every run from each start (one panel per start)."""
    m, a = result.metrics, result.arrays
    starts = m["starts_deg"]
    fig, axes = subplots(2, len(starts), figsize=(4.2 * len(starts), 6.5), squeeze=False)
    for j, pitch0 in enumerate(starts):
        ax, axt = axes[0, j], axes[1, j]
        for key, label, _, _ in RUNS:
            t, th = a[f"{key}_{pitch0:g}_t"], a[f"{key}_{pitch0:g}_theta"]
            ok = "recovers" if m[f"{pitch0:g}"][key]["recovered"] else "fails"
            style = "-" if key.endswith("@reaction") else ":"
            ax.plot(t, np.degrees(th), style, label=f"{label} ({ok})")
            axt.plot(t, a[f"{key}_{pitch0:g}_torque"], style)
        ax.set_title(f"from {pitch0:g}° at rest")
        ax.set_ylabel("pitch (deg)")
        ax.set_xlabel("time (s)")
        axt.set_ylabel("torque (N m)")
        axt.set_yscale("symlog", linthresh=10.0)
        axt.set_xlabel("time (s)")
        ax.set_xlim(0, min(m["t_final_s"], 10.0))
        axt.set_xlim(0, min(m["t_final_s"], 10.0))
    axes[0, 0].legend(fontsize=6.5, loc="upper right")
    fig.suptitle("M: each law on each plant (solid: the reaction plant, the real robot)")
    return [("m_mismatch.png", fig, caption(m))]


def caption(m: dict) -> str:
    """The figure's caption, every number from the metrics ``m``."""
    parts = []
    for pitch0 in m["starts_deg"]:
        row = m[f"{pitch0:g}"]
        good = [k for k, *_ in RUNS if row[k]["recovered"]]
        cert = row["lfb_paper@reaction"]
        parts.append(
            f"from {pitch0:g}°: {len(good)} of {len(RUNS)} runs recover "
            f"({', '.join(good) or 'none'}); the paper's law on the reaction plant "
            f"{'recovers' if cert['recovered'] else 'fails'} with its V1 rising to "
            f"{cert['max_V1_over_start']:.3g} times its start value (a certificate forbids any "
            f"rise); any recovery needs mu >= {row['mu_lower_bound']['reaction']:.2f} on the "
            f"reaction plant, {row['mu_lower_bound']['paper']:.2f} on the paper's"
        )
    return "M, no-slip model: " + "; ".join(parts) + "."


register("M", "Model mismatch: the paper's law on the real robot", "beyond the paper", plot)(run)
