"""Nominal metrics of a law on the nominal robot: its largest recovered tilt (a scan, then
bisection to a stated resolution) and, from starts up to that reach, its settling time,
peak torque, integral of T^2 and pitch ISE (accumulated at every integration step), with
and without a torque limit.

The largest recovered tilt is the largest start (from rest, deg) below which every scanned
start succeeds (:func:`twr.arena.protocol.succeeded`), refined by bisection between the last
success and the first failure of the scan: it assumes one threshold in that bracket and is
good to the stated resolution there.
"""

from __future__ import annotations

import math

import numpy as np

from twr.arena.protocol import FALL_ANGLE_DEG
from twr.arena.runs import Setup, run_starts

__all__ = ["largest_recovered_tilt", "nominal_metrics", "torque_limit", "MAX_TILT_DEG"]

#: Highest start the reach scan tries, deg (just short of the fall angle).
MAX_TILT_DEG = FALL_ANGLE_DEG - 1.0


def torque_limit(setup: Setup) -> float:
    """The nominal torque limit, N m: the torque that holds the body still at the sizes'
    ``limit_tilt_deg`` on the flat floor of the setup's plant."""
    tilt = math.radians(setup.size.limit_tilt_deg)
    return float(setup.plant.holding_torque(setup.params, tilt))


def largest_recovered_tilt(ctrl, setup: Setup, limit: float | None = None, seen=None) -> dict:
    """The reach (deg), its resolution, the runs it took and the scan's tilts; ``seen``
    (a dict) collects each run's row by its tilt, for the starts to reuse."""
    size = setup.size
    seen = {} if seen is None else seen
    scan = np.linspace(MAX_TILT_DEG / size.reach_scan, MAX_TILT_DEG, size.reach_scan)
    rows = run_starts(ctrl, setup, scan, limit)
    seen.update({row["tilt_deg"]: row for row in rows})
    ok = [r["outcome"] == "success" for r in rows]
    runs = len(rows)
    if all(ok):
        return {
            "reach_deg": float(scan[-1]),
            "resolution_deg": 0.0,
            "runs": runs,
            "note": f"recovers from every scanned start up to {scan[-1]:g} deg",
        }
    first_fail = ok.index(False)
    low = 0.0 if first_fail == 0 else float(scan[first_fail - 1])
    high = float(scan[first_fail])
    while high - low > size.reach_resolution_deg:
        mid = 0.5 * (low + high)
        runs += 1
        row = run_starts(ctrl, setup, [mid], limit)[0]
        seen[row["tilt_deg"]] = row
        if row["outcome"] == "success":
            low = mid
        else:
            high = mid
    return {"reach_deg": low, "resolution_deg": high - low, "runs": runs, "note": ""}


_METRICS = {
    "settling_time_pitch_s": "settling_time_pitch_s",
    "settling_time_speed_s": "settling_time_speed_abs_s",
    "peak_torque_Nm": "peak_torque_Nm",
    "torque_energy_N2m2s": "torque_energy_N2m2s",
    "ise_pitch_rad2s": "ise_pitch_rad2s",
}


def _start_rows(ctrl, setup: Setup, reach: float, limit: float | None, seen: dict) -> list:
    """The metrics of the starts at the sizes' fractions of ``reach``; a start the reach's
    search ran already (in ``seen``) is not run again (the same run gives the same row)."""
    tilts = [float(f * reach) for f in setup.size.start_fractions if f * reach > 0.0]
    if not tilts:
        return []
    missing = [t for t in tilts if t not in seen]
    if missing:
        seen.update({row["tilt_deg"]: row for row in run_starts(ctrl, setup, missing, limit)})
    cut = 0.8 * setup.size.horizon_s  # times in the last 20 % of the horizon read "more than"
    rows = []
    for row in (seen[t] for t in tilts):
        out = {"tilt_deg": row["tilt_deg"], "outcome": row["outcome"]}
        out.update({name: row[key] for name, key in _METRICS.items()})
        for name in ("settling_time_pitch_s", "settling_time_speed_s"):
            t = out[name]
            out[name.removesuffix("_s") + "_more_than"] = bool(not math.isfinite(t) or t > cut)
        rows.append(out)
    return rows


def nominal_metrics(ctrl, setup: Setup) -> dict:
    """The reach and the starts' metrics without a torque limit and with the nominal one."""
    out = {}
    for name, limit in (("unlimited", None), ("limited", torque_limit(setup))):
        seen = {}
        reach = largest_recovered_tilt(ctrl, setup, limit, seen)
        out[name] = {
            "torque_limit_Nm": limit,
            **reach,
            "starts": _start_rows(ctrl, setup, reach["reach_deg"], limit, seen),
        }
    return out
