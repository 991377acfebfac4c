"""Figures from result objects. Plot functions return a matplotlib Figure and never show it;
axes carry units."""

from __future__ import annotations

import io

import numpy as np
from matplotlib.figure import Figure

from twr.params import real_array, whole_number
from twr.sim.trajectory import Trajectory

__all__ = ["subplots", "plot_transient", "use_symlog_if_wide", "figure_png", "FIGURE_DPI"]

#: Resolution of the report's figures, dots per inch.
FIGURE_DPI = 110


def figure_png(fig: Figure, dpi: int = FIGURE_DPI, fmt: str = "png") -> bytes:
    """The PNG (or ``fmt``: pdf, svg...) bytes of ``fig``, rendered in memory (the report
    embeds these, never a file read back, so a file another process is writing cannot end up
    in it; the files are written from them atomically)."""
    buffer = io.BytesIO()
    fig.savefig(buffer, format=fmt, dpi=dpi)
    return buffer.getvalue()


#: Most panels along a side of a figure, and its largest side, inches.
MAX_PANELS, MAX_INCHES = 100, 200.0


def subplots(nrows: int = 1, ncols: int = 1, *, figsize, **kwargs):
    """(Figure, axes) of a grid, with constrained layout. The figure is not registered with
    pyplot, so drawing never selects or switches the user's backend (savefig renders it)."""
    nrows = whole_number(nrows, "nrows", low=1, high=MAX_PANELS)
    ncols = whole_number(ncols, "ncols", low=1, high=MAX_PANELS)
    size = real_array(figsize, "figsize")
    if size.shape != (2,) or not np.all((size > 0) & (size <= MAX_INCHES)):
        raise ValueError(
            f"figsize must be 2 numbers of inches in (0, {MAX_INCHES:g}]; got {figsize}"
        )
    fig = Figure(figsize=figsize, constrained_layout=True)
    return fig, fig.subplots(nrows, ncols, **kwargs)


def use_symlog_if_wide(ax, values, decades: float = 1.5) -> None:
    """Switch an axis to symlog when the nonzero |values| span more than ``decades`` decades
    (largest against the 10th percentile). The linear band around zero is the power of ten
    three decades below the largest value, so its tick labels stay apart."""
    v = np.abs(np.asarray(values, dtype=float))
    v = v[np.isfinite(v) & (v > 0)]
    if v.size and np.log10(v.max() / max(np.percentile(v, 10), 1e-12)) > decades:
        linthresh = 10.0 ** np.floor(np.log10(max(float(v.max()) / 1e3, 1e-6)))
        ax.set_yscale("symlog", linthresh=linthresh)


def plot_transient(
    trajectories: list[Trajectory], labels: list[str] | None = None, title: str | None = None
) -> Figure:
    """Pitch, pitch rate, speed (with its reference) and torque against time, one line per
    trajectory, in a 2x2 grid."""
    labels = labels or [t.meta.get("controller", f"run {i}") for i, t in enumerate(trajectories)]
    fig, axes = subplots(2, 2, figsize=(10, 6.5), sharex=True)
    (ax_p, ax_r), (ax_v, ax_t) = axes
    torques = []
    for traj, label in zip(trajectories, labels, strict=True):
        ax_p.plot(traj.t, np.degrees(traj.theta), label=label)
        ax_r.plot(traj.t, np.degrees(traj.thetadot), label=label)
        ax_v.plot(traj.t, traj.xdot, label=label)
        ax_t.plot(traj.t, traj.torque, label=label)
        torques.append(traj.torque)
    refs = {t.meta.get("speed_ref", 0.0) for t in trajectories}
    for ref in refs:
        ax_v.axhline(ref, color="0.4", ls="--", lw=0.8, label=f"reference {ref:g} m/s")
    limits = {t.meta.get("torque_limit") for t in trajectories} - {None}
    for lim in limits:
        for sign in (-1, 1):
            ax_t.axhline(sign * lim, color="0.4", ls=":", lw=0.8)
    ax_p.set_ylabel("pitch θ (deg)")
    ax_r.set_ylabel("pitch rate θ̇ (deg/s)")
    ax_v.set_ylabel("speed ẋ (m/s)")
    ax_t.set_ylabel("wheel torque T (N m)")
    use_symlog_if_wide(ax_t, np.concatenate(torques))
    for ax in axes[1]:
        ax.set_xlabel("time t (s)")
    for ax in axes.flat:
        ax.grid(True, alpha=0.3)
    ax_p.legend(loc="best", fontsize="small")
    ax_v.legend(loc="best", fontsize="small")
    if title:
        fig.suptitle(title)
    return fig
