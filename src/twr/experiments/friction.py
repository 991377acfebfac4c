"""F: the largest start from rest that each law turns back from, against the wheel-floor
friction coefficient mu, on both plants, in twr's Coulomb slip model and in MuJoCo side by
side, with the controller-independent bound of twr.hardware.contact. It says which of the paper's
experiments (85°, 86°, 28° at rest) can happen on a floor, on which plant, with what mu."""

from __future__ import annotations

import math
import multiprocessing
import os
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from twr.controllers import LFBController
from twr.controllers.lfb_reaction import LFBReactionController, design_lfb_reaction
from twr.design import design_lfb
from twr.experiments import ExperimentResult, register
from twr.experiments.common import rest_state, robot
from twr.figures.plotting import subplots
from twr.hardware.contact import mu_lower_bound
from twr.sim.slip import run_slip

#: (key, label, law, plant): the paper's law on both plants and the re-derived law on its own.
COMBOS = (
    ("lfb_paper@paper", "paper's LFB, paper plant", "lfb_paper", "paper"),
    ("lfb_paper@reaction", "paper's LFB, reaction plant", "lfb_paper", "reaction"),
    ("lfb_reaction@reaction", "re-derived LFB, reaction plant", "lfb_reaction", "reaction"),
)
#: The starts of the paper's experiments, degrees from the upright at rest.
PAPER_STARTS_DEG = (85.0, 86.0, 28.0)
#: A run has turned back when it completes its horizon (no fall, lift-off or chattering)
#: with |pitch| at the end below this fraction of its start: the certified paper law is slow
#: (from small tilts it ends a 5 s horizon at about half its start), so "upright at
#: the end" would judge its speed, not whether friction let it turn back.
TURNED_BACK_FRACTION = 0.75


def _mujoco():
    try:
        from twr.sim import mujoco as mujoco_sim
    except ImportError:  # the mujoco extra is not installed: F reports the slip model only
        return None
    return mujoco_sim


def _recovers(engine, params, ctrl, plant, mu, pitch_deg, run_) -> bool:
    x0 = rest_state(pitch_deg)
    if engine == "slip":
        out = run_slip(
            params, ctrl, plant=plant, mu=mu, initial_state=x0, t_final=run_["t_final_s"]
        )
    else:
        out = _mujoco().run(
            params, plant=plant, mu=mu, initial_state=x0, t_final=run_["t_final_s"],
            controller=ctrl, control_every=run_["mujoco_control_every"], record_every=100,
        )  # fmt: skip
    final = abs(out.summary["final_pitch_deg"])
    return out.summary["status"] == "completed" and final < TURNED_BACK_FRACTION * pitch_deg


def largest_start(recovers, high: float, steps: int, guess: float | None = None) -> float:
    """Largest start (deg) in [0, high] that ``recovers``, to the grid of ``high / 2^steps``,
    assuming the recoverable starts form an interval from 0; ``high`` when it recovers.

    Without ``guess`` a bisection (``steps`` runs); with one (a nearby answer: the other
    engine's, or the previous friction's) a walk on the same grid from the grid point at or
    below ``guess`` up or down to the boundary: the bisection's answer, in one to three runs
    when the guess is close."""
    if recovers(high):
        return high
    if guess is None:
        low = 0.0
        for _ in range(steps):
            mid = 0.5 * (low + high)
            low, high = (mid, high) if recovers(mid) else (low, mid)
        return low
    cell = high / 2**steps  # the bisection's grid: its answers are multiples of cell
    k = min(max(int(guess / cell), 0), 2**steps - 1)
    if recovers(k * cell) or k == 0:
        while k + 1 < 2**steps and recovers((k + 1) * cell):
            k += 1
        return k * cell
    while k > 1 and not recovers((k - 1) * cell):
        k -= 1
    return (k - 1) * cell


def _largest_starts(task) -> dict[str, float]:
    """engine -> the largest start (deg) one law turns back from on one plant at one mu: the
    slip model by bisection, then MuJoCo searched from the slip model's answer."""
    params, ctrl, plant, mu, engines, run_ = task
    out, guess = {}, None
    for engine in engines:

        def recovers(deg, engine=engine):
            return _recovers(engine, params, ctrl, plant, mu, deg, run_)

        out[engine] = guess = largest_start(
            recovers, run_["max_start_deg"], run_["bisection_steps"], guess
        )
    return out


def _map(fn, tasks: list) -> list:
    """``[fn(t) for t in tasks]`` over the machine's cores (separate processes: the runs are
    independent and each is a Python loop); in this process when there is one core."""
    workers = min(
        len(tasks), len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else 1
    )
    if workers <= 1:
        return [fn(t) for t in tasks]
    with ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("spawn")) as pool:
        return list(pool.map(fn, tasks))


def bound_largest_start(params, plant: str, mu: float) -> float:
    """Largest tilt (deg, below 90) from which the friction bound lets any law turn back:
    the tilt where :func:`twr.hardware.contact.mu_lower_bound` reaches ``mu`` (it grows with
    tilt)."""
    low, high = 0.0, math.radians(89.999)
    if mu_lower_bound(params, high, plant) <= mu:
        return math.degrees(high)
    for _ in range(60):
        mid = 0.5 * (low + high)
        low, high = (mid, high) if mu_lower_bound(params, mid, plant) <= mu else (low, mid)
    return math.degrees(low)


def run(scenario: dict, quick: bool) -> ExperimentResult:
    params = robot(scenario, plants=("paper", "reaction"))
    run_ = scenario["run"]
    laws = {
        "lfb_paper": LFBController(
            params, design_lfb(params, math.radians(scenario["lfb"]["theta_tilde_deg"]))
        ),
        "lfb_reaction": LFBReactionController(
            params,
            design_lfb_reaction(params, math.radians(scenario["lfb"]["reaction_theta_tilde_deg"])),
        ),
    }
    engines = ["slip"] + (["mujoco"] if _mujoco() is not None else [])
    mus = [float(m) for m in run_["mu"]]
    high, steps = run_["max_start_deg"], run_["bisection_steps"]
    metrics = {"mu": mus, "engines": engines, "max_start_deg": high, "bisection_steps": steps}
    arrays = {"mu": np.array(mus)}
    searches = [
        ("search", params, laws[law], plant, mu, engines, run_)
        for _, _, law, plant in COMBOS
        for mu in mus
    ]
    starts = [
        ("start", params, laws[law], plant, mus, engine, run_, start)
        for start in PAPER_STARTS_DEG
        for _, _, law, plant in COMBOS
        for engine in engines
    ]
    results = _map(_task, searches + starts)
    found, smallest = iter(results[: len(searches)]), iter(results[len(searches) :])
    for key, *_ in COMBOS:
        per_mu = [next(found) for _ in mus]
        for engine in engines:
            metrics[f"{key}_{engine}_largest_start_deg"] = [f[engine] for f in per_mu]
            arrays[f"{key}_{engine}"] = np.array(metrics[f"{key}_{engine}_largest_start_deg"])
    paper_starts = {}
    for start in PAPER_STARTS_DEG:
        row = paper_starts[f"{start:g}"] = {}
        for key, *_ in COMBOS:
            for engine in engines:
                row[f"{key}_{engine}_smallest_mu"] = next(smallest)
    for plant in ("paper", "reaction"):
        bound = [bound_largest_start(params, plant, mu) for mu in mus]
        metrics[f"bound_{plant}_largest_start_deg"] = bound
        arrays[f"bound_{plant}"] = np.array(bound)
        theta = np.linspace(1.0, 89.0, 89)
        arrays[f"mu_bound_{plant}"] = np.array(
            [mu_lower_bound(params, math.radians(d), plant) for d in theta]
        )
        metrics[f"mu_lower_bound_{plant}"] = {
            f"{d:g}": mu_lower_bound(params, math.radians(d), plant) for d in PAPER_STARTS_DEG
        }
    arrays["theta_deg"] = np.linspace(1.0, 89.0, 89)
    for start, row in paper_starts.items():
        for p in ("paper", "reaction"):
            row[f"mu_bound_{p}"] = metrics[f"mu_lower_bound_{p}"][start]
    metrics["paper_starts"] = paper_starts
    return ExperimentResult("F", metrics, arrays)


def _smallest_mu(params, ctrl, plant, mus, engine, run_, start) -> float | None:
    """The smallest mu of the grid at which a run from ``start`` (deg, at rest) turns back
    (None: at none). A direct run, not read off the largest-start curve: in MuJoCo the starts
    that turn back need not form an interval (lift-off windows above the largest contiguous
    one), so a start above the curve may recover and one below it may not."""
    for mu in sorted(mus):
        if _recovers(engine, params, ctrl, plant, mu, start, run_):
            return mu
    return None


def _task(task):
    """One unit of F's work: ("search", ...) of :func:`_largest_starts`, or ("start", ...)
    of :func:`_smallest_mu`."""
    kind, *args = task
    return _largest_starts(args) if kind == "search" else _smallest_mu(*args)


def plot(result: ExperimentResult):
    m, a = result.metrics, result.arrays
    fig, (ax, axb) = subplots(1, 2, figsize=(12.5, 4.8))
    styles = {"slip": "-o", "mujoco": "--s"}
    for key, label, _, _ in COMBOS:
        for engine in m["engines"]:
            ax.plot(a["mu"], a[f"{key}_{engine}"], styles[engine], label=f"{label} ({engine})")
    for plant, style in (("paper", ":"), ("reaction", "-.")):
        ax.plot(a["mu"], a[f"bound_{plant}"], style, color="k", label=f"friction bound, {plant}")
        axb.plot(a["theta_deg"], a[f"mu_bound_{plant}"], style, color="k", label=f"{plant} plant")
    for start in PAPER_STARTS_DEG:
        ax.axhline(start, color="0.8", lw=0.8)
        axb.axvline(start, color="0.8", lw=0.8)
    ax.set_xscale("log")
    ax.set_xlabel("wheel-floor friction coefficient mu")
    ax.set_ylabel("largest recovered start from rest (deg)")
    ax.legend(fontsize=6.5)
    axb.set_yscale("log")
    axb.set_xlabel("start tilt at rest (deg)")
    axb.set_ylabel("mu any recovery needs (lower bound)")
    axb.legend(fontsize=8)
    fig.suptitle("F: friction limits the recoverable start (grey: the paper's 85°, 86°, 28°)")
    return [("f_friction.png", fig, caption(m))]


def caption(m: dict) -> str:
    """The figure's caption, every number from the metrics ``m``."""
    parts = []
    for start, row in m["paper_starts"].items():
        need = (
            f"{start}°: any law needs mu >= {row['mu_bound_reaction']:.2f} on the reaction "
            f"plant ({row['mu_bound_paper']:.2f} on the paper's)"
        )
        best = row.get("lfb_reaction@reaction_slip_smallest_mu")
        got = (
            f"the re-derived law recovers in the slip model from mu = {best:g}"
            if best
            else ("the re-derived law recovers at no mu of the grid in the slip model")
        )
        parts.append(f"{need}; {got}")
    return "F (engines: " + ", ".join(m["engines"]) + "): " + "; ".join(parts) + "."


register("F", "Largest recoverable start against friction", "beyond the paper", plot)(run)
