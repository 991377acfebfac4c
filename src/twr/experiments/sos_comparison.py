"""Experiment S's certified regions of both laws on both plants: the baseline LQR's set
certified by sums of squares (:mod:`twr.analysis.sos_region`) and the LFB's analytic Omega_1, each
against its own empirical region of attraction on the S grid."""

from __future__ import annotations

import math

import numpy as np

from twr.analysis.region import RoaResult, empirical_roa, wilson_interval
from twr.analysis.sos_region import (
    SosCertificate,
    certify_lqr,
    compare_with_roa,
    lfb_compare_with_roa,
    lfb_rest_tilt_deg,
)
from twr.controllers.lfb_reaction import LFBReactionController
from twr.design import DEFAULT_REACTION_THETA_TILDE_DEG, lfb_gains, lqr_family
from twr.figures.sos_region_plot import RegionPanel, certified_regions_figure

__all__ = ["certified_regions", "certified_regions_plot", "certified_regions_caption", "PLANTS"]

#: The plants of the comparison: the paper's (the reproduction) and the reaction plant.
PLANTS = ("paper", "reaction")


def certified_regions(params, spec: dict, grid, sim: dict, simulated: dict):
    """(metrics, arrays) of the comparison. ``spec`` is the scenario's ``[sos]`` table,
    ``grid`` the (pitch deg, rate deg/s) axes, ``sim`` the empirical runs' settings and
    ``simulated`` the plants whose empirical regions S has simulated already: plant name ->
    ``(lfb, roa)`` with its LFB controller and ``roa["lfb"]``, ``roa["lqr"]``."""
    try:
        import cvxpy  # noqa: F401 (the optional "sos" extra)
    except ImportError:
        return {"skipped": "cvxpy is not installed (pip install twr[sos])"}, {}
    th, rt = grid
    metrics: dict = {"plants": {}}
    arrays: dict = {}
    total = 0.0
    for plant in spec["plants"]:
        lqr = lqr_family(params, plant=plant)  # the S baseline's weights, designed for plant
        cert = certify_lqr(
            params, lqr, plant=plant, solver=spec["solver"],
            sampling={"n_runs": spec["sampling_runs"], "t_final": spec["sampling_t_final_s"]},
        )  # fmt: skip
        total += cert.solve_time_s
        if plant in simulated:
            lfb, roa = simulated[plant]
            roa_lqr, roa_lfb = roa["lqr"], roa["lfb"]
        else:
            tt = math.radians(DEFAULT_REACTION_THETA_TILDE_DEG)
            lfb = LFBReactionController(params, lfb_gains(params, "designed", tt, plant))
            roa_lqr = empirical_roa(params, lqr, th, rt, plant=plant, **sim)
            roa_lfb = empirical_roa(params, lfb, th, rt, plant=plant, **sim)
        metrics["plants"][plant] = {
            "lqr": {**cert.to_dict(), **compare_with_roa(cert, roa_lqr)},
            "lfb": {
                "law": lfb.name if hasattr(lfb, "name") else "LFB",
                "theta_tilde_deg": math.degrees(lfb.theta_tilde),
                "certified_tilt_deg": lfb_rest_tilt_deg(lfb),
                **lfb_compare_with_roa(roa_lfb),
            },
        }
        arrays[f"sos_{plant}_outcome_lqr"] = roa_lqr.outcome
        arrays[f"sos_{plant}_outcome_lfb"] = roa_lfb.outcome
        arrays[f"sos_{plant}_certified_lfb"] = roa_lfb.certified
    metrics["solve_time_s"] = total
    return metrics, arrays


def _roa(arrays, th, rt, outcome, certified=None) -> RoaResult:
    conv = int(np.sum(outcome == 0))
    return RoaResult(
        theta_deg=th, rate_deg_s=rt, outcome=outcome, converged_fraction=conv / outcome.size,
        interval=wilson_interval(conv, outcome.size), certified=certified,
    )  # fmt: skip


def certified_regions_plot(metrics: dict, arrays: dict):
    """The figure of the comparison from the saved result: per plant the LFB's Omega_1 and the
    LQR's SOS set, each over its own simulated grid."""
    th, rt = arrays["theta_deg"], arrays["rate_deg_s"]
    panels = []
    for plant, m in metrics["sos"]["plants"].items():
        lfb, lqr = m["lfb"], m["lqr"]
        roa_lfb = _roa(
            arrays, th, rt, arrays[f"sos_{plant}_outcome_lfb"], arrays[f"sos_{plant}_certified_lfb"]
        )
        roa_lqr = _roa(arrays, th, rt, arrays[f"sos_{plant}_outcome_lqr"])
        panels.append(
            RegionPanel(
                f"{plant} plant, LFB Ω1: rest tilt {lfb['certified_tilt_deg']:.1f}°, "
                f"{lfb['certified_fraction_of_empirical']:.0%} of converged",
                roa_lfb,
            )
        )
        panels.append(
            RegionPanel(
                f"{plant} plant, LQR by SOS: rest tilt {lqr['certified_tilt_deg']:.1f}°, "
                f"{lqr['certified_fraction_of_empirical']:.0%} of converged",
                roa_lqr,
                SosCertificate.from_dict(lqr),
            )
        )
    return certified_regions_figure(panels, ncols=2)


def certified_regions_caption(metrics: dict) -> str:
    """The caption of :func:`certified_regions_plot`, formatted from the metrics."""
    parts = []
    for plant, m in metrics["sos"]["plants"].items():
        lqr, lfb = m["lqr"], m["lfb"]
        verdict = "verified" if lqr["verified"] else "NOT verified"
        parts.append(
            f"{plant} plant: the LQR's SOS set ({verdict}: exact Gram check and "
            f"{lqr['sampling'].get('n_runs', 0)} runs from its boundary) reaches a rest tilt of "
            f"{lqr['certified_tilt_deg']:.1f}° and covers "
            f"{lqr['certified_fraction_of_empirical']:.1%} of the LQR's converged grid states "
            f"({lqr['certified_failed']} certified states failed, "
            f"{lqr['certified_in_transit']} still in transit at the horizon), found in "
            f"{lqr['solve_time_s']:.1f} s over {lqr['bisection']['steps']} levels; the LFB's Ω1 "
            f"reaches {lfb['certified_tilt_deg']:.1f}° and covers "
            f"{lfb['certified_fraction_of_empirical']:.1%} of its own"
        )
    return (
        "Each law's certified set over its own simulated grid (zero speed error). "
        + "; ".join(parts)
        + "."
    )
