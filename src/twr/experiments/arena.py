"""A: the arena's leaderboard (docs/arena.md): every built-in law through the same protocol on
each robot and plant of the scenario, with the rule-designed and the tuned entry of each.

The units of each arena run over the machine's cores (separate processes); the figures are a
bar chart of the robustness scores, a radar chart per law (its score on each kind) and the
per-perturbation curves (success at each point of each kind's grid).
"""

from __future__ import annotations

import math
import multiprocessing
import os
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import replace

import numpy as np

from twr.arena import run_arena, sizes
from twr.arena.kinds import KIND_NAMES
from twr.arena.run import entry_line
from twr.experiments import ExperimentResult, register
from twr.figures.plotting import subplots
from twr.params import RobotParams
from twr.robot import Robot, robot_preset

__all__ = ["run", "plot", "caption", "standing"]


def _pool_mapper(pool):
    def mapper(fn, tasks):
        futures = {pool.submit(fn, task): i for i, task in enumerate(tasks)}
        for future in as_completed(futures):
            yield futures[future], future.result()

    return mapper


def _workers(asked: int) -> int:
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else 1
    return max(1, min(int(asked), cores))


def _missing(value) -> bool:
    """None, or NaN (a cached result reads every null back as NaN)."""
    return value is None or (isinstance(value, float) and math.isnan(value))


def _label(entry: dict) -> str:
    return f"{entry['controller']} ({entry['variant']})"


def standing(arena: dict, law: str = "lfb") -> dict:
    """Where the entries whose name starts with ``law`` stand in one arena's leaderboard: each
    one's rank (1 + the number of entries that score higher, so ties share a rank) among the
    scored entries and its score, and the best entries (all of those with the top score)."""
    scored = _scored(arena)
    scores = [e["robustness_score"] for e in scored]
    top = max(scores, default=math.nan)
    out = {"best": [_label(e) for e in scored if e["robustness_score"] == top],
           "best_score": top, "entries": len(scored)}  # fmt: skip
    for entry in sorted(scored, key=lambda e: -e["robustness_score"]):
        if entry["controller"].startswith(law):
            rank = 1 + sum(s > entry["robustness_score"] for s in scores)
            out[_label(entry)] = {"rank": rank, "score": entry["robustness_score"]}
    return out


def _robots(scenario: dict) -> list[Robot]:
    """The scenario's preset robots, or the one robot given (``twr experiment A --robot``:
    its parameters only, so the motor kind does not apply to it)."""
    given = scenario.get("robot")
    if given is None:
        return [robot_preset(name) for name in scenario["arena"]["robots"]]
    params = RobotParams(**{k: v for k, v in given.items() if k != "plant"})
    return [Robot(params, source="the given robot")]


def run(scenario: dict, quick: bool) -> ExperimentResult:
    """Every (robot, plant) arena of the scenario."""
    spec = scenario["arena"]
    size = replace(sizes(spec["quick_size"]), horizon_s=float(spec["horizon_s"]))
    workers = _workers(spec["workers"])
    arenas = []
    context = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(workers, mp_context=context) if workers > 1 else _Here() as pool:
        mapper = _pool_mapper(pool) if workers > 1 else None
        for base in _robots(scenario):
            for plant in spec["plants"]:
                robot = base.on(plant)
                kwargs = {"mapper": mapper} if mapper else {}
                arenas.append(run_arena(list(spec["entrants"]), robot, size, progress=False,
                                        tune_laws=spec["tune"], **kwargs))  # fmt: skip
    leaderboard, standings = {}, {}
    for arena in arenas:
        key = f"{arena['robot'].removeprefix('preset ')} on {arena['plant']}"
        leaderboard[key] = {_label(e): e.get("robustness_score") for e in arena["entries"]}
        standings[key] = standing(arena)
    metrics = {
        "success_rule": arenas[0]["success_rule"],
        "score_rule": arenas[0]["score_rule"],
        "size": size.to_dict(),
        "workers": workers,
        "leaderboard": leaderboard,
        "lfb_standing": standings,
        "lines": {
            k: [entry_line(e) for e in a["entries"]]
            for k, a in zip(leaderboard, arenas, strict=True)
        },  # fmt: skip
        "arenas": arenas,
    }
    return ExperimentResult("A", metrics, {})


class _Here:
    """A stand-in for a pool when the units run in this process."""

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False


def _scored(arena: dict) -> list[dict]:
    """The entries with a score (not those whose law failed)."""
    return [e for e in arena["entries"] if not _missing(e.get("robustness_score"))]


def plot(result: ExperimentResult):
    """The leaderboard, a radar chart per law and the per-perturbation curves."""
    m = result.metrics
    arenas = m["arenas"]
    figs = []
    fig, axes = subplots(1, len(arenas), figsize=(4.2 * len(arenas) + 1.5, 3.8), squeeze=False)
    for ax, (key, arena) in zip(axes[0], zip(m["leaderboard"], arenas, strict=True), strict=True):
        entries = sorted(_scored(arena), key=lambda e: e["robustness_score"])
        ax.barh([_label(e) for e in entries], [e["robustness_score"] for e in entries])
        ax.set_xlim(0, 1)
        ax.set_xlabel("robustness_score (mean of the kinds' scores)")
        ax.set_ylabel("entry (law, designed or tuned)")
        ax.set_title(f"A: {key}", fontsize="medium")
        ax.grid(True, axis="x", alpha=0.3)
    figs.append(("a_leaderboard.png", fig, caption(m)))
    for i, (key, arena) in enumerate(zip(m["leaderboard"], arenas, strict=True)):
        entries = _scored(arena)
        if not entries:
            continue
        fig, axes = subplots(1, len(entries), figsize=(3.3 * len(entries), 3.6), squeeze=False,
                             subplot_kw={"projection": "polar"})  # fmt: skip
        angles = np.linspace(0, 2 * np.pi, len(KIND_NAMES), endpoint=False)
        for ax, entry in zip(axes[0], entries, strict=True):
            values = [np.nan if _missing(entry["scores"][k]) else entry["scores"][k]
                      for k in KIND_NAMES]  # fmt: skip
            closed = np.append(values, values[0])
            ax.plot(np.append(angles, angles[0]), closed, "o-")
            ax.fill(np.append(angles, angles[0]), np.nan_to_num(closed), alpha=0.2)
            ax.set_xticks(angles, [k.replace("_", " ") for k in KIND_NAMES], fontsize="x-small")
            ax.set_ylim(0, 1)
            ax.set_xlabel("kind", fontsize="x-small")
            ax.set_ylabel("score", fontsize="x-small")
            ax.set_title(_label(entry), fontsize="small")
        figs.append((f"a_radar_{i}.png", fig,
                     f"A, {key}: each law's score on each perturbation kind (0 at the centre, 1 "
                     "at the rim; a kind that does not apply is left out)."))  # fmt: skip
        fig, axes = subplots(2, 4, figsize=(16, 6.5))
        for ax, kind in zip(axes.flat, KIND_NAMES, strict=True):
            for j, entry in enumerate(entries):
                grid = entry["grids"][kind]
                if _missing(grid.get("score")):
                    continue
                ok = [o == "success" for o in grid["outcomes"]]
                ax.plot(range(len(ok)), np.array(ok) + 0.04 * j, "o-", ms=3, label=_label(entry))
                ax.set_xticks(range(len(ok)), grid["labels"], rotation=60, fontsize="x-small")
            ax.set_yticks([0, 1], ["fails", "succeeds"])
            ax.set_xlabel("grid point")
            ax.set_ylabel("outcome")
            ax.set_title(kind.replace("_", " "), fontsize="medium")
            ax.grid(True, alpha=0.3)
        axes.flat[0].legend(fontsize="x-small")
        figs.append((f"a_curves_{i}.png", fig,
                     f"A, {key}: success at each point of each kind's grid (the outcome of each "
                     "run is in metrics.json; curves offset slightly to stay apart)."))  # fmt: skip
    return figs


def caption(m: dict) -> str:
    """The leaderboard's caption, every number from the metrics ``m``."""
    parts = []
    for key, stand in m["lfb_standing"].items():
        lfb = [f"{name} rank {v['rank']} of {stand['entries']} ({v['score']:.3f})"
               for name, v in stand.items() if isinstance(v, dict)]  # fmt: skip
        best = ", ".join(stand["best"]) or "none"
        top = "none" if _missing(stand["best_score"]) else f"{stand['best_score']:.3f}"
        parts.append(f"{key}: best {best} ({top}); "
                     + ("; ".join(lfb) or "no LFB entry scored"))  # fmt: skip
    return (
        f"A, the arena's leaderboard (robustness_score, {m['score_rule']}; {m['success_rule']}; "
        f"runs of {m['size']['horizon_s']:g} s). Where the LFB laws stand: "
        + " | ".join(parts)
        + "."
    )


register("A", "The arena: every law through the same protocol", "beyond the paper", plot)(run)
