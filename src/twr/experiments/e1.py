"""E1: upright stabilisation and speed tracking from 85 degrees (paper Fig. 3)."""

from __future__ import annotations

import math

import numpy as np

from twr.analysis.claims import CLAIM_SETTLING_S, FINAL_PITCH_TOL_DEG, FINAL_SPEED_TOL
from twr.design import settling_lower_bound, slowest_rate_bound
from twr.experiments import ExperimentResult, register
from twr.experiments.common import (
    gains_dict,
    lfb_gain_sets,
    rest_state,
    robot,
    traj_arrays,
    traj_metrics,
)
from twr.experiments.figures import comparison_figure, filmstrip, info_panel
from twr.plants.model import holding_torque
from twr.sim.batching import Group, simulate_groups
from twr.util.serialise import value_text


def plot(result: ExperimentResult):
    m, a = result.metrics, result.arrays
    ref = m["speed_ref_m_s"]
    fig = comparison_figure(
        a,
        ["designed", "paper"],
        ["LFB, designed gains", "LFB, paper scaling"],
        f"E1 (Fig. 3): LFB from {m['pitch0_deg']:g}° with a {ref:g} m/s speed reference",
        speed_ref=ref,
    )
    d, p = m["designed"], m["paper"]
    info_panel(
        fig,
        [
            f"certified tilt θ̃ = {d['theta_tilde_deg']:.1f}°, k1 = {d['k1']:.1f}",
            f"slowest linear rate: designed {d['slowest_rate_per_s']:.3f} /s,",
            f"   paper scaling {p['slowest_rate_per_s']:.4f} /s "
            f"(bound {m['rate_bound_per_s']:.3f} /s)",
            f"(a bound on modes for θ̃ = {d['theta_tilde_deg']:g}°, not on settling)",
            f"loop settling: designed {_settling(d)},",
            f"   paper {_settling(p)}",
            f"torque at t = 0: {d['initial_torque_Nm']:.0f} N m",
            f"(holding torque at {m['pitch0_deg']:g}°: {m['holding_torque_Nm']:.0f} N m)",
            f"peak speed: {d['peak_speed_m_s']:.1f} / {p['peak_speed_m_s']:.1f} m/s",
        ],
        fontsize=8.5,
    )
    params = robot(result.meta.get("scenario") or {})
    times = FILMSTRIP_TIMES_S
    strip = filmstrip(
        params, a, "designed", times, f"E1: the designed LFB from {m['pitch0_deg']:g}°, to scale"
    )
    return [("e1_transient.png", fig, caption(m)), ("e1_filmstrip.png", strip, strip_caption(m))]


#: Instants of the E1 filmstrip, s: the fast first swing, then the slow return of the speed.
FILMSTRIP_TIMES_S = (0.0, 0.25, 0.5, 1.0, 2.0, 5.0, 20.0)


def strip_caption(m: dict) -> str:
    """The filmstrip's caption, its numbers from the metrics ``m``."""
    return (
        f"The designed run of the figure above, drawn to scale at "
        f"{', '.join(f'{t:g}' for t in FILMSTRIP_TIMES_S)} s (the samples nearest to them). "
        f"`twr simulate --controller lfb --theta-tilde {m['designed']['theta_tilde_deg']:g} "
        f"--pitch0 {m['pitch0_deg']:g} --speed-ref {m['speed_ref_m_s']:g} --out run` and "
        "`twr animate run --out e1.gif` make the animation of the same run."
    )


def _settling(x: dict) -> str:
    return value_text(x["loop_settling_time_s"], ".1f", "settling", " s")


def _settles(x: dict, t_final: float) -> str:
    t = x["loop_settling_time_s"]
    return f"settle in {t:.0f} s" if math.isfinite(t) else f"do not settle within {t_final:g} s"


def caption(m: dict) -> str:
    """The figure's caption, every number taken from the metrics ``m``."""
    d, p = m["designed"], m["paper"]
    return (
        f"Both certified LFB designs start from {m['pitch0_deg']:g}°. The paper's scaling "
        f"leaves a mode at {p['slowest_rate_per_s']:.2g} /s (final pitch "
        f"{p['final_pitch_error_deg']:.3g}°); the designed gains reach the rate bound "
        f"{m['rate_bound_per_s']:.3g} /s and {_settles(d, m['t_final_s'])}, against the "
        f"paper's {CLAIM_SETTLING_S:g} s. The torque at t = 0 is {d['initial_torque_Nm']:.3g} "
        f"N m (symlog axis) and the speed leaves the {m['speed_ref_m_s']:g} m/s reference by "
        f"up to {d['peak_speed_error_m_s']:.3g} m/s."
    )


def _long_run(params, ctrl, x0, ref, run_: dict, rate: float) -> dict:
    """Convergence judged over ``convergence_time_constants`` of the slowest linear mode (at
    least ``convergence_min_horizon_s``), on the C engine: converged means inside
    |pitch| < FINAL_PITCH_TOL_DEG and |speed error| < FINAL_SPEED_TOL at the end;
    ``convergence_time_s`` is when it entered that box for good (NaN if it did not)."""
    from twr.sim.simulate import simulate

    n_tc = run_["convergence_time_constants"]
    least = run_["convergence_min_horizon_s"]
    horizon = max(least, n_tc / rate) if rate > 0 else least
    dt = run_["dt_s"]
    every = max(1, round(0.1 / dt))
    horizon = math.ceil(horizon / (dt * every)) * every * dt  # whole recording periods
    tr = simulate(
        params=params,
        controller=ctrl,
        initial_state=x0,
        t_final=horizon,
        dt=dt,
        record_every=every,
        speed_ref=ref,
        engine="c",
    )
    outside = (np.abs(np.degrees(tr.theta)) >= FINAL_PITCH_TOL_DEG) | (
        np.abs(tr.xdot - ref) >= FINAL_SPEED_TOL
    )
    outside |= ~np.isfinite(tr.theta)
    converged = bool(tr.status == 0 and not outside[-1])
    last = np.nonzero(outside)[0]
    when = float(tr.t[last[-1] + 1]) if converged and last.size else 0.0
    return {
        "convergence_horizon_s": float(horizon),
        "convergence_horizon_time_constants": float(n_tc),
        "converged": converged,
        "convergence_time_s": when if converged else math.nan,
        "fell_over_convergence_horizon": bool(tr.status != 0),
    }


@register("E1", "Upright stabilisation and speed tracking from 85°", "Fig. 3", plot)
def run(scenario: dict, quick: bool) -> ExperimentResult:
    params = robot(scenario)
    run_ = scenario["run"]
    tt = scenario["lfb"]["theta_tilde_deg"]
    ctrls = lfb_gain_sets(params, tt)
    names = list(ctrls)
    ref = run_["speed_ref_m_s"]
    x0 = rest_state(run_["pitch0_deg"])
    runs = simulate_groups(
        params,
        [Group(c, x0) for c in ctrls.values()],
        t_final=run_["t_final_s"],
        dt=run_["dt_s"],
        record_every=run_["record_every"],
        speed_ref=ref,
    )
    metrics = {
        "pitch0_deg": run_["pitch0_deg"],
        "speed_ref_m_s": ref,
        "t_final_s": run_["t_final_s"],
        "claim_horizon_s": run_["claim_horizon_s"],
    }
    arrays = {}
    horizon = run_["claim_horizon_s"]
    for i, name in enumerate(names):
        tr = runs[i][0]
        m = traj_metrics(tr, ref)
        m.update(gains_dict(params, ctrls[name]))
        k = int(np.searchsorted(tr.t, horizon))
        if k < len(tr.t):
            m["pitch_at_claim_horizon_deg"] = float(np.degrees(tr.theta[k]))
            m["speed_at_claim_horizon_m_s"] = float(tr.xdot[k])
        m.update(_long_run(params, ctrls[name], x0, ref, run_, m["slowest_rate_per_s"]))
        m["fell"] = bool(tr.status != 0 or m["fell_over_convergence_horizon"])
        metrics[name] = m
        arrays.update(traj_arrays(tr, name))
    bound = slowest_rate_bound(params, ctrls["designed"].gains.k1)
    metrics["rate_bound_per_s"] = bound
    # ln(50)/rate: how long a single mode at the bound takes to shrink to 2 %; the bound holds
    # for the modes of a design with this theta_tilde, not for the settling of any one signal
    metrics["mode_2pct_time_at_bound_s"] = settling_lower_bound(bound)
    metrics["holding_torque_Nm"] = float(holding_torque(params, math.radians(run_["pitch0_deg"])))
    return ExperimentResult("E1", metrics, arrays)
