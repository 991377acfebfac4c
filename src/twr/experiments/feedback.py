"""N: beyond the paper, an imperfect feedback path. Both laws run as sampled controllers with
a transport delay (the torque computed from a sample reaches the wheels some control periods
later) and with white measurement noise (:mod:`twr.hardware.sensing`); how much delay each tolerates
from a small tilt, and what noise costs in pitch and in torque."""

from __future__ import annotations

import math

import numpy as np

from twr.analysis.region import Outcome, classify
from twr.design import lqr_family
from twr.experiments import ExperimentResult, register
from twr.experiments.common import lfb_controller, rest_state, robot
from twr.experiments.tradeoff import plot_tradeoff, tradeoff_conclusion, tradeoff_rows
from twr.figures.plotting import subplots
from twr.hardware.sensing import SensorModel
from twr.sim.simulate import SimStatus, simulate

CONTROLLERS = ("lfb", "lqr")


def _rms_second_half(traj, signal: np.ndarray) -> np.ndarray:
    """RMS of ``signal`` (members x samples) over the second half of the horizon (NaN for a
    member that ended early)."""
    half = traj.t >= traj.t[-1] / 2
    with np.errstate(invalid="ignore"):
        return np.sqrt(np.mean(signal[:, half] ** 2, axis=1))


def _plot(result: ExperimentResult):
    m, a = result.metrics, result.arrays
    fig, axes = subplots(1, 3, figsize=(14, 4.4))
    delays = np.array(m["delay_ms"])
    noise = np.array(m["noise_scale"])
    for c, style in zip(CONTROLLERS, ("o-", "s--"), strict=True):
        name = m["names"][c]
        rms = a[f"delay_{c}_rms_pitch_deg"]
        fell = a[f"delay_{c}_fell"].astype(bool)
        (line,) = axes[0].semilogy(delays[~fell], rms[~fell], style, label=name)
        if fell.any():
            axes[0].plot(
                delays[fell],
                np.full(fell.sum(), 30.0),
                "x",
                ms=9,
                color=line.get_color(),
                label=f"{name}: fell",
            )
        x = np.maximum(noise, noise[noise > 0].min() / 3)  # zero noise drawn at the left edge
        axes[1].loglog(x, a[f"noise_{c}_rms_pitch_deg"], style, label=name)
        axes[2].loglog(x, a[f"noise_{c}_rms_torque_Nm"], style, label=name)
    axes[0].set_xlabel("transport delay (ms)")
    axes[0].set_ylabel("RMS pitch, second half of the run (deg)")
    axes[0].set_title(f"delay at {m['control_rate_hz']:g} Hz control, from {m['pitch0_deg']:g}°")
    axes[1].set_xlabel("noise scale (1 = std of the base noise)")
    axes[1].set_ylabel("RMS pitch, second half (deg)")
    axes[1].set_title("measurement noise: pitch")
    axes[2].set_xlabel("noise scale (1 = std of the base noise)")
    axes[2].set_ylabel("RMS torque, second half (N m)")
    axes[2].set_title("measurement noise: torque")
    for ax in axes:
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize="small")
    base = m["base_noise_std"]
    caption = (
        f"Left: how much transport delay each law tolerates (crosses: the robot fell); every "
        f"delay up to {m['max_tolerated_delay_ms']['lfb']:g} ms lets the LFB converge, up to "
        f"{m['max_tolerated_delay_ms']['lqr']:g} ms the LQR. Middle and right: measurement noise "
        f"(base std {base['speed_m_s']:g} m/s, {base['pitch_deg']:g}°, "
        f"{base['pitch_rate_deg_s']:g}°/s, averaged over {m['n_seeds']} seeds) moves the "
        "pitch and the torque; compare which law turns noise into torque."
    )
    rows = m["tradeoff"]["rows"]
    fig2 = plot_tradeoff(rows, "N: delay margin and noise against bandwidth")
    text = m["tradeoff"]["conclusion"]["text"]
    return [
        ("n_feedback.png", fig, caption),
        ("n_tradeoff.png", fig2, f"LQRs over a range of r with the LFB on the curve: {text}."),
    ]


@register("N", "Delay and measurement noise", "beyond the paper", _plot)
def run(scenario: dict, quick: bool) -> ExperimentResult:
    params = robot(scenario)
    rn, nz, dl = scenario["run"], scenario["noise"], scenario["delay"]
    ctrls = {
        "lfb": lfb_controller(params, scenario["lfb"]["theta_tilde_deg"], scenario["lfb"]["gains"]),
        "lqr": lqr_family(params),
    }
    period = rn["control_period_s"]
    sim = dict(
        params=params,
        t_final=rn["t_final_s"],
        dt=rn["dt_s"],
        control_period=period,
        record_every=rn["record_every"],
        speed_ref=0.0,
        engine="numpy",
    )
    start = rest_state(rn["pitch0_deg"])
    base = np.array(
        [0.0, nz["speed_m_s"], math.radians(nz["pitch_deg"]), math.radians(nz["pitch_rate_deg_s"])]
    )
    metrics = {
        "pitch0_deg": rn["pitch0_deg"],
        "control_rate_hz": 1.0 / period,
        "delay_ms": [d * period * 1e3 for d in dl["periods"]],
        "noise_scale": list(nz["scales"]),
        "n_seeds": nz["n_seeds"],
        "base_noise_std": {k: nz[k] for k in ("speed_m_s", "pitch_deg", "pitch_rate_deg_s")},
        "names": {
            "lfb": f"LFB (designed, θ̃ = {scenario['lfb']['theta_tilde_deg']:g}°)",
            "lqr": "LQR baseline",
        },
        "max_tolerated_delay_ms": {},
        "noise": {},
    }
    arrays = {}
    for c, ctrl in ctrls.items():
        rms, fell, converged = [], [], []
        for d in dl["periods"]:
            traj = simulate(
                controller=ctrl,
                initial_state=start[None],
                sensor=SensorModel(delay_periods=int(d)),
                **sim,
            )
            outcome = classify(traj)[0]
            fell.append(outcome == Outcome.FAILED)
            converged.append(outcome == Outcome.CONVERGED)
            rms.append(_rms_second_half(traj, np.degrees(traj.theta))[0])
        arrays[f"delay_{c}_rms_pitch_deg"] = np.array(rms)
        arrays[f"delay_{c}_fell"] = np.array(fell)
        arrays[f"delay_{c}_converged"] = np.array(converged)
        # tolerated: every delay up to this one converges (inside the convergence ball at the
        # end of the run)
        tolerated = math.nan
        for ms, ok in zip(metrics["delay_ms"], converged, strict=True):
            if not ok:
                break
            tolerated = ms
        metrics["max_tolerated_delay_ms"][c] = tolerated

        pitch_rms, torque_rms, fell_fraction = [], [], []
        starts = np.repeat(start[None], nz["n_seeds"], axis=0)
        for scale in nz["scales"]:
            traj = simulate(
                controller=ctrl,
                initial_state=starts,
                sensor=SensorModel(noise_std=tuple(scale * base), seed=nz["seed"]),
                **sim,
            )
            done = np.asarray(traj.status) == SimStatus.COMPLETED
            fell_fraction.append(float(np.mean(~done)))
            pitch_rms.append(
                float(np.mean(_rms_second_half(traj, np.degrees(traj.theta))[done]))
                if done.any()
                else math.nan
            )
            torque_rms.append(
                float(np.mean(_rms_second_half(traj, traj.torque)[done]))
                if done.any()
                else math.nan
            )
        arrays[f"noise_{c}_rms_pitch_deg"] = np.array(pitch_rms)
        arrays[f"noise_{c}_rms_torque_Nm"] = np.array(torque_rms)
        metrics["noise"][c] = {
            "rms_pitch_deg": pitch_rms,
            "rms_torque_Nm": torque_rms,
            "fell_fraction": fell_fraction,
        }
    rows = tradeoff_rows(
        params,
        ctrls["lfb"],
        scenario["tradeoff"]["r"],
        sim,
        start,
        base,
        nz["n_seeds"],
        nz["seed"],
    )
    metrics["tradeoff"] = {"rows": rows, "conclusion": tradeoff_conclusion(rows)}
    return ExperimentResult("N", metrics, arrays)
