"""The fairness step: every law gets the same tuning budget for the same objective.

A seeded random search over the entrant's tunable options (:attr:`Entrant.tunables`: uniform
in each range, or in its logarithm): ``candidates`` designs, the rule's own first, each run
from every tuning start under the nominal torque limit. The objective, the same for every law:
the mean over the starts of the loop's settling time (the later of the pitch's 2 % band and
the speed's 0.02 m/s band, s), where a run that does not succeed (or settles within the last
20 % of the horizon) costs twice the horizon. The search reports its seed, its candidates and
its runs; it is a search, not an optimum.
"""

from __future__ import annotations

import math

import numpy as np

from twr.arena.nominal import torque_limit
from twr.arena.runs import Setup, run_starts

__all__ = ["OBJECTIVE", "objective", "tune", "TUNING_SEED"]

#: Seed of the search.
TUNING_SEED = 7
OBJECTIVE = (
    "mean loop settling time (s) over the tuning starts under the nominal torque limit; a run "
    "that does not succeed or settles in the last 20 % of the horizon costs 2 x the horizon"
)


def objective(ctrl, setup: Setup) -> float:
    """The tuning objective of a controller (s, lower is better)."""
    horizon = setup.size.horizon_s
    penalty = 2.0 * horizon
    costs = []
    for row in run_starts(ctrl, setup, setup.size.tuning_starts_deg, torque_limit(setup)):
        settle = max(row["settling_time_pitch_s"], row["settling_time_speed_abs_s"])
        good = row["outcome"] == "success" and math.isfinite(settle) and settle <= 0.8 * horizon
        costs.append(settle if good else penalty)
    return float(np.mean(costs))


def _candidate(tunables: dict, rng) -> dict:
    out = {}
    for name, t in tunables.items():
        if t.log:
            out[name] = float(math.exp(rng.uniform(math.log(t.low), math.log(t.high))))
        else:
            out[name] = float(rng.uniform(t.low, t.high))
    return out


def tune(entrant, setup: Setup, build, seed: int = TUNING_SEED) -> dict:
    """The search for ``entrant`` (its ``tunables``), ``build(options) -> Controller``
    making a candidate (a design that raises is a failed candidate at the penalty)."""
    size = setup.size
    rng = np.random.default_rng(seed)
    candidates = [{}]  # the rule's own design first
    if entrant.tunables:
        candidates += [_candidate(entrant.tunables, rng) for _ in range(size.tuning_candidates - 1)]
    costs, failures = [], 0
    for options in candidates:
        try:
            ctrl = build(options)
        except ValueError:
            failures += 1
            costs.append(2.0 * size.horizon_s)
            continue
        costs.append(objective(ctrl, setup))
    best = int(np.argmin(costs))
    return {
        "seed": seed,
        "candidates": len(candidates),
        "runs": len(candidates) * len(size.tuning_starts_deg),
        "design_failures": failures,
        "objective": OBJECTIVE,
        "designed_cost_s": costs[0],
        "best_cost_s": costs[best],
        "best_options": candidates[best],
        "best_is_designed": best == 0,
        "tunables": {
            k: [t.low, t.high, "log" if t.log else "linear"] for k, t in entrant.tunables.items()
        },
    }
