"""Figures of the experiments, drawn from saved result arrays (never during computation).
Every function returns a matplotlib Figure with labelled axes and units."""

from __future__ import annotations

import math

import numpy as np
from matplotlib.figure import Figure

from twr.figures.drawing import draw_robot
from twr.figures.plotting import subplots, use_symlog_if_wide
from twr.util.serialise import value_text

__all__ = ["comparison_figure", "pair_rows", "info_panel", "filmstrip"]


def comparison_figure(
    arrays: dict,
    prefixes: list[str],
    labels: list[str],
    title: str,
    *,
    speed_ref: float | None = None,
    torque_limit: float | None = None,
    t_max: float | None = None,
) -> Figure:
    """Pitch, pitch rate, running ISE of pitch, wheel torque and speed against time for each
    run (``prefix`` names its arrays, see :func:`twr.experiments.common.traj_arrays`), all
    runs in each panel; the torque (and the speed, when it spans decades) on symlog axes."""
    fig, axes = subplots(2, 3, figsize=(13, 6.8))
    panels = [
        ("pitch_deg", "pitch θ (deg)"),
        ("rate_deg_s", "pitch rate θ̇ (deg/s)"),
        ("ise_rad2s", "ISE of pitch ∫θ² dt (rad² s)"),
        ("torque_Nm", "wheel torque T (N m)"),
        ("speed_m_s", "speed ẋ (m/s)"),
    ]
    styles = ["-", "--", "-.", ":"]
    for ax, (key, ylabel) in zip(axes.flat, panels, strict=False):
        every = []
        for i, (prefix, label) in enumerate(zip(prefixes, labels, strict=True)):
            t, y = arrays[f"{prefix}_t"], arrays[f"{prefix}_{key}"]
            ax.plot(t, y, styles[i % 4], lw=1.4, label=label)
            every.append(y)
        if key in ("torque_Nm", "speed_m_s"):
            use_symlog_if_wide(ax, np.concatenate(every))
        if key == "speed_m_s" and speed_ref is not None:
            ax.axhline(speed_ref, color="0.3", lw=0.8, ls=":", label=f"reference {speed_ref:g} m/s")
        if key == "torque_Nm" and torque_limit is not None:
            for s in (-1, 1):
                ax.axhline(s * torque_limit, color="0.3", lw=0.8, ls=":")
        if key == "pitch_deg":
            ax.axhline(0.0, color="0.5", lw=0.6)
        ax.set_ylabel(ylabel)
        ax.grid(True, alpha=0.3)
        if t_max is not None:
            ax.set_xlim(0, t_max)
    for ax in list(axes.flat)[:5]:
        ax.set_xlabel("time t (s)")
    axes[0, 0].legend(loc="best", fontsize="small")
    axes[1, 1].legend(loc="best", fontsize="small")
    info = axes[1, 2]
    info.axis("off")
    fig.suptitle(title)
    return fig


def pair_rows(lf: dict, lq: dict, rows, width: int = 22, col: int = 9) -> list[str]:
    """Monospace table lines ``label  LFB  LQR`` for ``rows`` of (label, metric key, format,
    scale) taken from the two metric dicts."""

    def cell(value, spec: str, key: str = "") -> str:
        # a space before each column keeps long words apart; "not settled" / "none" for a
        # value that does not exist
        if isinstance(value, float) and math.isnan(value):
            return f" {value_text(value, key=key):>{col - 1}}"
        return f" {value:>{col - 1}{spec}}"

    lines = [f"{'':{width}}{cell('LFB', '')}{cell('LQR', '')}"]
    for label, key, spec, scale in rows:
        a, b = lf[key], lq[key]
        if scale != 1:
            a, b = a * scale, b * scale
        lines.append(f"{label:{width}}{cell(a, spec, key)}{cell(b, spec, key)}")
    return lines


def info_panel(fig: Figure, lines: list[str], fontsize: float = 8.5) -> None:
    """Write the numbers of a comparison in the spare (sixth) panel of
    :func:`comparison_figure`."""
    ax = fig.axes[5]
    ax.text(
        0.0,
        1.0,
        "\n".join(lines),
        va="top",
        family="monospace",
        fontsize=fontsize,
        transform=ax.transAxes,
    )


def filmstrip(params, arrays: dict, prefix: str, times, title: str) -> Figure:
    """The robot drawn to scale at the recorded samples nearest to ``times`` (s) of the run
    ``prefix`` of ``arrays`` (as :func:`.common.traj_arrays` names them): a poster of the
    animation that ``twr animate`` makes of the same run."""
    t = arrays[f"{prefix}_t"]
    pitch, speed = arrays[f"{prefix}_pitch_deg"], arrays[f"{prefix}_speed_m_s"]
    torque = arrays[f"{prefix}_torque_Nm"]
    lived = np.flatnonzero(np.isfinite(pitch))
    fig, axes = subplots(1, len(times), figsize=(2.0 * len(times), 2.6))
    for ax, when in zip(np.atleast_1d(axes), times, strict=True):
        k = int(lived[np.argmin(np.abs(t[lived] - when))])
        draw_robot(ax, params, [0.0, speed[k], math.radians(pitch[k]), 0.0], torque[k])
        ax.set_title(f"t = {t[k]:.3g} s, θ = {pitch[k]:.3g}°", fontsize=8)
        ax.set_xlabel("from the axle, m", fontsize=7)
        ax.set_ylabel("height, m", fontsize=7)
        ax.tick_params(labelsize=6)
    fig.suptitle(title, fontsize=10)
    return fig
