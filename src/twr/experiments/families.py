"""C1 and C3 run against every LQR family of :data:`twr.design.pareto.FAMILIES`: the same protocol
(equal settling time, equal initial torque) with each family's weights, one table row each."""

from __future__ import annotations

import math

from twr.design.matching import match_initial_torque, match_settling_time
from twr.design.pareto import FAMILIES
from twr.experiments.common import rest_state, traj_metrics
from twr.sim.batching import Group, simulate_groups

__all__ = ["c1_match", "c1_families", "c3_families"]

_C1_KEYS = ("peak_torque_Nm", "torque_energy_N2m2s", "ise_pitch_rad2s", "loop_settling_time_s")
_C3_KEYS = (
    "torque_total_variation_Nm",
    "torque_oscillations",
    "pitch_oscillations",
    "overshoot_pitch_pct",
    "loop_settling_time_s",
)


def _row(fam, match, lfb_m, lqr_m, keys) -> dict:
    row = {
        "family": fam.name,
        "description": fam.description,
        "weights": {**fam.base(), match.parameter: match.value},
        "tuned": match.parameter,
        "matched": match.matched,
        "residual": match.residual,
        "lqr": {k: lqr_m[k] for k in keys},
    }
    if lfb_m is not None:
        row["lfb"] = {k: lfb_m[k] for k in keys}
    return row


def c1_match(params, lfb, scenario: dict, parameter: str, bounds, base_weights=None):
    """C1's equal-settling-time match of an LQR to ``lfb`` (tuning ``parameter`` within
    ``bounds``, the other weights from ``base_weights`` over the baseline's)."""
    run, mc = scenario["run"], scenario["matching"]
    return match_settling_time(
        params,
        lfb,
        theta0=math.radians(run["pitch0_deg"]),
        t_final=run["t_final_s"],
        dt=run["dt_s"],
        record_every=run["record_every"],
        quantity=mc["quantity"],
        parameter=parameter,
        bounds=tuple(bounds),
        n_grid=mc["n_grid"],
        rounds=mc["rounds"],
        base_weights=base_weights,
    )


def c1_families(params, lfb, scenario: dict, main_match) -> list[dict]:
    """The equal-settling-time protocol of C1 with each family (the Bryson family reuses
    ``main_match``): per family, the LQR's metrics and the LFB/LQR ratios of peak torque,
    ∫T² and pitch ISE (NaN where no LQR of the family matched)."""
    rows = []
    lfb_m = traj_metrics(main_match.details["traj_lfb"])
    for fam in FAMILIES:
        if fam.name == "bryson" and main_match.parameter == fam.settling_parameter:
            match = main_match
        else:
            match = c1_match(
                params, lfb, scenario, fam.settling_parameter, fam.settling_bounds, fam.weights
            )
        tq = match.details["traj_lqr"]
        if tq is None or not match.matched:
            rows.append({"family": fam.name, "description": fam.description, "matched": False})
            continue
        row = _row(fam, match, None, traj_metrics(tq), _C1_KEYS)
        for k, short in (
            ("peak_torque_Nm", "peak_torque"),
            ("torque_energy_N2m2s", "torque_energy"),
            ("ise_pitch_rad2s", "ise"),
        ):
            row[f"{short}_ratio_lfb_over_lqr"] = lfb_m[k] / row["lqr"][k]
        rows.append(row)
    return rows


def c3_families(params, lfb, scenario: dict) -> list[dict]:
    """The equal-initial-torque protocol of C3 with each family: per family, the LQR's torque
    total variation, sign changes, overshoot and settling, and the LFB's."""
    run = scenario["run"]
    theta0 = math.radians(run["pitch0_deg"])
    x0 = rest_state(run["pitch0_deg"])
    matches = [
        match_initial_torque(
            params,
            lfb,
            theta0=theta0,
            parameter=f.torque_parameter,
            bounds=f.torque_bounds,
            base_weights=f.weights,
        )
        for f in FAMILIES
    ]
    runs = simulate_groups(
        params,
        [Group(lfb, x0)] + [Group(m.controller, x0) for m in matches],
        t_final=run["t_final_s"],
        dt=run["dt_s"],
        record_every=run["record_every"],
        speed_ref=run["speed_ref_m_s"],
    )
    lfb_m = traj_metrics(runs[0][0])
    rows = []
    for fam, match, tr in zip(FAMILIES, matches, runs[1:], strict=True):
        row = _row(fam, match, lfb_m, traj_metrics(tr[0]), _C3_KEYS)
        row["lqr"]["status"] = traj_metrics(tr[0])["status"]
        rows.append(row)
    return rows
