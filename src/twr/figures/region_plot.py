"""The LFB law's stability region in the (theta, thetadot) plane at a given wheel speed: the
certified set Omega_1 (corrected constants) with the printed constants' larger set (the paper's
law; the reaction plant's law has no printed constant), the
boundary of Omega_0 (which does not depend on the speed), the singular lines |theta| =
theta_tilde, and optionally the empirical region of attraction
(:func:`twr.analysis.region.empirical_roa`) as coloured grid points."""

from __future__ import annotations

import math

import numpy as np
from matplotlib.figure import Figure

from twr.analysis.region import Outcome, RoaResult, level_set_grid
from twr.controllers import lfb_reaction
from twr.controllers.lfb import LFBController
from twr.params import finite_real, whole_number

__all__ = ["region_figure", "plane_grid"]


#: Most points along a side of the region plot's grid.
MAX_GRID = 10_000


def plane_grid(lfb: LFBController, n: int = 241, rate_max_deg_s: float | None = None):
    """Grid axes (theta deg, rate deg/s) covering |theta| < 90 deg and the rates Omega_1
    reaches (default: twice the largest certified rate at theta = 0, at least 30 deg/s)."""
    n = whole_number(n, "n", low=2, high=MAX_GRID)
    if rate_max_deg_s is not None:
        rate_max_deg_s = finite_real(rate_max_deg_s, "rate_max_deg_s", "deg/s", positive=True)
    theta = np.linspace(-89.5, 89.5, n)
    if rate_max_deg_s is None:
        probe = level_set_grid(lfb.params, lfb, [0.0], np.linspace(0.0, 2000.0, 4001))
        certified = probe["rate_deg_s"][probe["certified"][0]]
        rate_max_deg_s = max(30.0, 2.0 * float(certified.max()) if certified.size else 30.0)
    return theta, np.linspace(-rate_max_deg_s, rate_max_deg_s, n)


def region_figure(
    lfb: LFBController,
    *,
    speed: float = 0.0,
    speed_ref: float = 0.0,
    roa: RoaResult | None = None,
    grid: tuple[np.ndarray, np.ndarray] | None = None,
) -> Figure:
    """The figure described in the module; ``speed`` and ``speed_ref`` in m/s."""
    theta, rate = grid if grid is not None else plane_grid(lfb)
    g = level_set_grid(lfb.params, lfb, theta, rate, speed=speed, speed_ref=speed_ref)
    fig = Figure(figsize=(6.4, 4.8), layout="constrained")
    ax = fig.add_subplot()
    T, R = np.meshgrid(theta, rate, indexing="ij")
    reaction = isinstance(lfb, lfb_reaction.LFBReactionController)
    handles = [ax.fill([], [], color="tab:green", alpha=0.45, label="Ω1 certified (corrected)")[0]]
    if not reaction:  # the reaction plant's law has no printed constant
        ax.contourf(T, R, g["certified_printed"].astype(float), levels=[0.5, 1.5],
                    colors=["tab:orange"], alpha=0.25)  # fmt: skip
        handles.append(
            ax.fill([], [], color="tab:orange", alpha=0.25, label="Ω1 with the printed constants")[
                0
            ]
        )
    ax.contourf(T, R, g["certified"].astype(float), levels=[0.5, 1.5], colors=["tab:green"],
                alpha=0.45)  # fmt: skip
    level0 = lfb.omega0_level()
    if np.nanmin(g["V0"]) < level0:
        ax.contour(T, R, g["V0"], levels=[level0], colors=["tab:purple"], linewidths=1.2)
    tt = math.degrees(lfb.theta_tilde)
    for sign in (-1, 1):
        ax.axvline(sign * tt, color="k", ls="--", lw=1)
    why = "certified tilt: its singularity or the floor" if reaction else "singular"
    handles += [
        ax.plot([], [], color="tab:purple", lw=1.2, label="Ω0 boundary (V0 = its level)")[0],
        ax.plot([], [], "k--", lw=1, label=f"θ̃ = ±{tt:.1f}° ({why})")[0],
    ]
    if roa is not None:
        RT, RR = np.meshgrid(roa.theta_deg, roa.rate_deg_s, indexing="ij")
        for code, style in ((Outcome.CONVERGED, "b."), (Outcome.FAILED, "rx")):
            mask = roa.outcome == code
            handles.append(
                ax.plot(RT[mask], RR[mask], style, ms=3, label=f"simulated: {Outcome.NAMES[code]}")[
                    0
                ]  # fmt: skip
            )
    ax.set_xlabel("pitch θ (deg)")
    ax.set_ylabel("pitch rate θ̇ (deg/s)")
    ax.set_xlim(theta[0], theta[-1])
    ax.set_ylim(rate[0], rate[-1])
    ax.set_title(f"stability region at ẋ = {speed:g} m/s (reference {speed_ref:g} m/s)")
    ax.legend(handles=handles, loc="upper right", fontsize=8)
    return fig
