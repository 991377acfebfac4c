"""N's trade-off curve: LQRs over a range of bandwidths, the LFB and the linear law with the
LFB's linear poles, each with its delay margin (:mod:`twr.analysis.margins`) and the RMS pitch and
torque that measurement noise causes, against the loop's gain crossover frequency."""

from __future__ import annotations

import math

import numpy as np

from twr.analysis.margins import controller_margins
from twr.design import lqr_family
from twr.design.matching import match_polynomial
from twr.figures.plotting import subplots
from twr.hardware.sensing import SensorModel
from twr.sim.simulate import SimStatus, simulate

__all__ = ["tradeoff_rows", "tradeoff_conclusion", "plot_tradeoff"]


def _noise_rms(ctrl, sim: dict, start, noise_std, n_seeds: int, seed: int) -> tuple[float, float]:
    traj = simulate(
        controller=ctrl,
        initial_state=np.repeat(np.asarray(start)[None], n_seeds, axis=0),
        sensor=SensorModel(noise_std=tuple(noise_std), seed=seed),
        **sim,
    )
    done = np.asarray(traj.status) == SimStatus.COMPLETED
    if not done.any():
        return math.nan, math.nan
    half = traj.t >= traj.t[-1] / 2
    with np.errstate(invalid="ignore"):
        pitch = np.sqrt(np.mean(np.degrees(traj.theta[:, half]) ** 2, axis=1))
        torque = np.sqrt(np.mean(traj.torque[:, half] ** 2, axis=1))
    return float(np.mean(pitch[done])), float(np.mean(torque[done]))


def tradeoff_rows(params, lfb, r_values, sim: dict, start, noise_std, n_seeds, seed) -> list:
    """One row per loop: ``kind`` (lqr, lfb, lfb_poles_linear), its r (LQR), crossover
    (rad/s), delay margin (s), phase margin (deg) and noise RMS of pitch (deg) and torque
    (N m) over the second half of the run at the base noise."""
    loops = [("lqr", f"LQR r = {r:g}", lqr_family(params, r=float(r)), float(r)) for r in r_values]
    loops.append(("lfb", lfb.name, lfb, math.nan))
    placed = match_polynomial(params, lfb).controller
    loops.append(("lfb_poles_linear", "linear law with the LFB's poles", placed, math.nan))
    rows = []
    for kind, label, ctrl, r in loops:
        m = controller_margins(params, ctrl)
        pitch, torque = _noise_rms(ctrl, sim, start, noise_std, n_seeds, seed)
        rows.append(
            {
                "kind": kind,
                "label": label,
                "r": r,
                "crossover_rad_s": m["crossover_rad_s"],
                "delay_margin_s": m["delay_margin_s"],
                "phase_margin_deg": m["phase_margin_deg"],
                "rms_pitch_deg": pitch,
                "rms_torque_Nm": torque,
            }
        )
    return rows


def _at(rows, w, key):
    """The LQR curve's ``key`` interpolated (log-log) at crossover ``w`` (NaN outside it)."""
    lq = sorted((r for r in rows if r["kind"] == "lqr"), key=lambda r: r["crossover_rad_s"])
    x = np.log([r["crossover_rad_s"] for r in lq])
    y = np.array([r[key] for r in lq], dtype=float)
    if not (x[0] <= math.log(w) <= x[-1]) or not np.all(np.isfinite(y)) or np.any(y <= 0):
        return math.nan
    return float(np.exp(np.interp(math.log(w), x, np.log(y))))


def tradeoff_conclusion(rows: list) -> dict:
    """What the curve supports, as numbers and a sentence built from them: the LQRs whose
    delay margin is at least the LFB's, their noise RMS against the LFB's, and the LQR curve
    at the LFB's crossover where the curve reaches it."""
    lfb = next(r for r in rows if r["kind"] == "lfb")
    w, d = lfb["crossover_rad_s"], lfb["delay_margin_s"]
    at = {k: _at(rows, w, k) for k in ("delay_margin_s", "rms_pitch_deg", "rms_torque_Nm")}
    lq = [r for r in rows if r["kind"] == "lqr" and math.isfinite(r["rms_pitch_deg"])]
    tolerant = [r for r in lq if r["delay_margin_s"] >= d]
    text = (
        f"the LFB crosses over at {w:.3g} rad/s with a delay margin of {1e3 * d:.3g} ms "
        f"(the linear law with its poles has the same margins); "
    )
    if tolerant:
        best = max(tolerant, key=lambda r: r["delay_margin_s"])
        text += (
            f"{len(tolerant)} of the {len(lq)} LQRs tolerate at least as much delay (up to "
            f"{1e3 * best['delay_margin_s']:.3g} ms at r = {best['r']:g}, crossover "
            f"{best['crossover_rad_s']:.3g} rad/s, noise RMS {best['rms_pitch_deg']:.2g}° and "
            f"{best['rms_torque_Nm']:.2g} N m against the LFB's {lfb['rms_pitch_deg']:.2g}° and "
            f"{lfb['rms_torque_Nm']:.2g} N m): the LFB's delay tolerance is that of its "
            "linearisation, and LQRs reach it"
        )
    else:
        text += "no LQR of the curve tolerates as much delay"
    return {
        "lfb_crossover_rad_s": w,
        "lqr_curve_at_lfb_crossover": at,
        "n_lqr_at_least_lfb_delay_margin": len(tolerant),
        "text": text,
    }


def plot_tradeoff(rows: list, title: str):
    """Delay margin and noise RMS (pitch, torque) against crossover frequency; returns a
    Figure."""

    fig, axes = subplots(1, 3, figsize=(14, 4.2))
    lq = sorted((r for r in rows if r["kind"] == "lqr"), key=lambda r: r["crossover_rad_s"])
    others = [r for r in rows if r["kind"] != "lqr"]
    for ax, key, label in zip(
        axes,
        ("delay_margin_s", "rms_pitch_deg", "rms_torque_Nm"),
        ("delay margin (s)", "RMS pitch under noise (deg)", "RMS torque under noise (N m)"),
        strict=True,
    ):
        ax.loglog(
            [r["crossover_rad_s"] for r in lq], [r[key] for r in lq], "o-", label="LQR, r varied"
        )
        # the linear law with the LFB's poles sits on the LFB: an open diamond around its star
        for r in sorted(others, key=lambda r: r["kind"] == "lfb"):
            lfb = r["kind"] == "lfb"
            ax.loglog(
                r["crossover_rad_s"],
                r[key],
                "*" if lfb else "D",
                ms=9 if lfb else 14,
                mfc=None if lfb else "none",
                label=r["label"],
            )
        ax.set_xlabel("gain crossover frequency (rad/s)")
        ax.set_ylabel(label)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize="small")
    fig.suptitle(title)
    return fig
