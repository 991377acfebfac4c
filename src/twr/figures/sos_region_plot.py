"""Certified sets over empirical regions of attraction in the (theta, thetadot) plane at zero
speed error: the LQR's SOS set {V <= rho} (:mod:`twr.analysis.sos_region`), the LFB's Omega_1
(:mod:`twr.analysis.region`) and the simulated outcome of each grid state, one panel per law and
plant."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from matplotlib.figure import Figure

from twr.analysis.region import Outcome, RoaResult
from twr.analysis.sos_region import SosCertificate

__all__ = ["RegionPanel", "certified_regions_figure"]

#: Outcome colours of the grid states (converged, in transit, failed).
OUTCOME_STYLE = {Outcome.CONVERGED: "b.", Outcome.TRANSIT: "y.", Outcome.FAILED: "rx"}


@dataclass
class RegionPanel:
    """One panel: its title, the empirical region, and the certificate drawn over it (an SOS
    certificate, or an LFB law whose Omega_1 is the empirical result's certified mask)."""

    title: str
    roa: RoaResult
    sos: SosCertificate | None = None


def _sos_slice(cert: SosCertificate, theta_deg, rate_deg_s):
    th, rt = np.meshgrid(np.radians(theta_deg), np.radians(rate_deg_s), indexing="ij")
    z = np.stack([np.zeros(th.shape), th, rt], axis=-1)
    return cert.V(z) / cert.rho if cert.rho > 0 else np.full(th.shape, np.inf)


def certified_regions_figure(
    panels: list[RegionPanel], suptitle: str = "", ncols: int | None = None
) -> Figure:
    """The panels in rows of ``ncols`` (all in one row by default): grid outcomes as points,
    the SOS set's boundary (solid) or the LFB's Omega_1 (filled, from the certified mask of its
    grid)."""
    ncols = ncols or len(panels)
    nrows = -(-len(panels) // ncols)
    fig = Figure(figsize=(5.2 * ncols, 4.6 * nrows), layout="constrained")
    axes = fig.subplots(nrows, ncols, squeeze=False).ravel()[: len(panels)]
    for ax, panel in zip(axes, panels, strict=True):
        roa = panel.roa
        T, R = np.meshgrid(roa.theta_deg, roa.rate_deg_s, indexing="ij")
        for code, style in OUTCOME_STYLE.items():
            mask = roa.outcome == code
            ax.plot(T[mask], R[mask], style, ms=3, label=f"simulated: {Outcome.NAMES[code]}")
        if panel.sos is not None:
            th = np.linspace(roa.theta_deg[0], roa.theta_deg[-1], 401)
            rt = np.linspace(roa.rate_deg_s[0], roa.rate_deg_s[-1], 401)
            level = _sos_slice(panel.sos, th, rt)
            verdict = "verified" if panel.sos.verified else "NOT verified"
            if np.nanmin(level) <= 1.0:
                ax.contour(th, rt, level.T, levels=[1.0], colors=["tab:green"], linewidths=1.8)
            ax.plot(
                [],
                [],
                color="tab:green",
                lw=1.8,
                label=f"SOS V ≤ ρ ({verdict}, rest tilt {panel.sos.certified_tilt_deg:.1f}°)",
            )
        elif roa.certified is not None:
            ax.contourf(
                T, R, roa.certified.astype(float), levels=[0.5, 1.5], colors=["tab:green"],
                alpha=0.35,
            )  # fmt: skip
            ax.fill([], [], color="tab:green", alpha=0.35, label="Ω1 certified (analytic)")
        ax.set_xlabel("pitch θ (deg)")
        ax.set_ylabel("pitch rate θ̇ (deg/s)")
        ax.set_title(panel.title, fontsize=10)
        ax.legend(fontsize=7, loc="upper right")
    if suptitle:
        fig.suptitle(suptitle)
    return fig
