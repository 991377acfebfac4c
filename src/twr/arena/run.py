"""The arena run: every contender through the protocol, as units of work that may run in
any order and anywhere (a serial loop, or Dask through ``mapper``), each stored as it
finishes (:class:`~twr.arena.store.UnitStore`), then assembled into entries.

A contender is a built-in entrant (its name in :data:`twr.arena.entrants.ENTRANTS`) or a
plug-in (``FILE.py:Class``). Each gets two entries: ``designed`` (its rule) and ``tuned``
(the best design of the tuning search, :mod:`twr.arena.tuning`; the same runs when the
search kept the rule's design). A contender that misbehaves (a plug-in that raises, returns
NaN or the wrong shape, or takes too long; a design that fails on the robot) gets an entry
with ``error``, one line, and the others go on.
"""

from __future__ import annotations

import hashlib
import math
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from twr.arena.cost import COST_STATE, step_times
from twr.arena.entrants import ENTRANTS, get_entrant
from twr.arena.kinds import KIND_NAMES, KINDS
from twr.arena.nominal import nominal_metrics
from twr.arena.plugins import RUN_LIMIT_S, STEP_LIMIT_S, PluginFault, build_plugin, plugin_name
from twr.arena.protocol import SUCCESS_RULE, Sizes
from twr.arena.runs import SEED, Setup, kind_applies, run_kind
from twr.arena.store import UnitStore
from twr.arena.tuning import TUNING_SEED, tune
from twr.hardware.motor import MotorModel
from twr.params import RobotParams
from twr.plants import get_plant
from twr.robot import Robot
from twr.util.progress import Progress

__all__ = [
    "probe",
    "Contender",
    "run_arena",
    "compute_unit",
    "serial_mapper",
    "SCORE_RULE",
    "PARTS",
    "entry_line",
]

#: How the robustness score is made of the kinds' scores.
SCORE_RULE = (
    "a kind's score is the fraction of successes over its grid; robustness_score is the mean "
    "of the kinds' scores over the kinds that apply to the robot (each kind weighs the same)"
)
#: The units of one contender's entry besides its tuning search.
PARTS = ("nominal", "cost", *KIND_NAMES)


@dataclass(frozen=True)
class Contender:
    """A built-in entrant (``ref`` its name) or a plug-in (``ref`` = ``FILE.py:Class``)."""

    ref: str

    @property
    def plugin(self) -> bool:
        return self.ref not in ENTRANTS

    @property
    def name(self) -> str:
        return plugin_name(self.ref) if self.plugin else self.ref


def _setup(task: dict) -> Setup:
    motor = None if task["motor"] is None else MotorModel(**task["motor"])
    robot = Robot(
        RobotParams(**task["params"]), get_plant(task["plant"]), motor, None, task["robot"]
    )
    return Setup(robot, robot.plant, Sizes(**task["size"]))


def _build(task: dict, setup: Setup, options: dict):
    contender = Contender(task["ref"])
    if contender.plugin:
        return build_plugin(
            contender.ref, setup.params, setup.plant, task["step_limit_s"], task["run_limit_s"]
        )
    return get_entrant(contender.ref).design(setup.params, setup.plant, **options)


def compute_unit(task: dict) -> dict:
    """One unit of work (plain data in, plain data out, so it runs on any Dask worker):
    ``{"ok": True, "value": ...}`` or ``{"ok": False, "error": one line}``."""
    start = time.perf_counter()
    result = _compute(task)
    result["seconds"] = time.perf_counter() - start  # wall time here, on this machine's load
    return result


def _compute(task: dict) -> dict:
    setup = _setup(task)
    part, options = task["part"], task["options"]
    try:
        if part == "tuning":
            entrant = get_entrant(task["ref"]) if not Contender(task["ref"]).plugin else None
            if entrant is None:
                return {"ok": True, "value": None}
            value = tune(entrant, setup, lambda o: _build(task, setup, o), TUNING_SEED)
            return {"ok": True, "value": value}
        ctrl = _build(task, setup, options)
        if part == "nominal":
            value = nominal_metrics(ctrl, setup)
            describe = None if Contender(task["ref"]).plugin else getattr(ctrl, "describe", None)
            value["design"] = describe() if callable(describe) else None
        elif part == "cost":
            value = step_times(ctrl, setup.size.cost_calls, task["run_limit_s"])
        else:
            why = kind_applies(part, setup, ctrl)
            value = (
                {"kind": part, "score": None, "not_applicable": why}
                if why
                else run_kind(ctrl, setup, part)
            )
        return {"ok": True, "value": value}
    except PluginFault as exc:
        return {"ok": False, "error": str(exc)}
    except ValueError as exc:  # a design that cannot be made for this robot, or a bad loop
        name = Contender(task["ref"]).name
        return {"ok": False, "error": f"{name}: {str(exc).splitlines()[0]}"}


def probe(task: dict) -> dict:
    """A plug-in built and called once on a few states before its units run: a law that
    raises, returns NaN or the wrong shape, or is too slow shows it here, in one call, not in
    every unit. ``{"ok": True}`` or ``{"ok": False, "error": one line}``."""
    setup = _setup(task)
    try:
        ctrl = _build(task, setup, {})
        for n in (1, 3):
            ctrl(np.tile(COST_STATE, (n, 1)), 0.0)
    except PluginFault as exc:
        return {"ok": False, "error": str(exc)}
    return {"ok": True}


def serial_mapper(fn: Callable, tasks: list) -> Iterable[tuple[int, dict]]:
    """Run the tasks one after the other here: (index, result) as each finishes."""
    for i, task in enumerate(tasks):
        yield i, fn(task)


def _task_base(robot: Robot, size: Sizes, step_limit_s: float, run_limit_s: float) -> dict:
    return {
        "robot": robot.source,
        "params": robot.params.to_dict(),
        "plant": robot.plant.name,
        "motor": None if robot.motor is None else robot.motor.to_dict(),
        "size": size.to_dict(),
        "step_limit_s": step_limit_s,
        "run_limit_s": run_limit_s,
    }


def _key(task: dict) -> dict:
    """What a stored unit is found by: the contender, the part, the options, and for a
    plug-in the SHA-256 of its file (an edited law is run again)."""
    return {k: task[k] for k in ("ref", "part", "options", "source")}


def _source(c: Contender) -> str:
    if not c.plugin:
        return ""  # a built-in law is the code, whose version the store's setup holds
    path = c.ref.rpartition(":")[0]
    try:
        return hashlib.sha256(Path(path).read_bytes()).hexdigest()
    except OSError:  # reported by the probe
        return ""


def run_arena(
    contenders: list[str],
    robot: Robot,
    size: Sizes,
    *,
    out=None,
    resume: bool = False,
    version: str = "",
    mapper: Callable = serial_mapper,
    progress: bool = True,
    tune_laws: bool = True,
    step_limit_s: float = STEP_LIMIT_S,
    run_limit_s: float = RUN_LIMIT_S,
) -> dict:
    """The arena of ``contenders`` (entrant names or ``FILE.py:Class``) on ``robot`` (its
    plant the robot's): the JSON-able result with ``entries`` and what they depend on."""
    base = _task_base(robot, size, step_limit_s, run_limit_s)
    store = None
    if out is not None:
        setup_key = {k: v for k, v in base.items() if k not in ("robot",)}
        store = UnitStore(out, {**setup_key, "version": version}, resume)
    contenders = [Contender(c) for c in contenders]
    sources = {c.ref: _source(c) for c in contenders}
    faults = {}  # a plug-in that fails its probe runs no unit
    for c in contenders:
        if c.plugin:
            checked = probe({**base, "ref": c.ref, "part": "probe", "options": {}, "source": ""})
            if not checked["ok"]:
                faults[c.ref] = checked
    live = [c for c in contenders if c.ref not in faults]
    base = {**base, "source": ""}
    phase1 = [
        {**base, "ref": c.ref, "part": p, "options": {}, "source": sources[c.ref]}
        for c in live
        for p in PARTS
    ]
    if tune_laws:
        phase1 += [
            {**base, "ref": c.ref, "part": "tuning", "options": {}} for c in live if not c.plugin
        ]
    bar = Progress(len(phase1), enabled=progress)
    results = _run_tasks(phase1, store, mapper, bar)
    tunings = {t["ref"]: results[i] for i, t in enumerate(phase1) if t["part"] == "tuning"}
    phase2 = []
    for ref, tuning in tunings.items():
        value = tuning.get("value") if tuning["ok"] else None
        if value and not value["best_is_designed"]:
            phase2 += [
                {**base, "ref": ref, "part": p, "options": value["best_options"]} for p in PARTS
            ]
    bar.total += len(phase2)
    results2 = _run_tasks(phase2, store, mapper, bar)
    bar.close()
    done = {
        (t["ref"], t["part"], _options_key(t["options"])): r
        for t, r in zip(phase1 + phase2, results + results2, strict=True)
    }
    for ref, fault in faults.items():
        done.update({(ref, p, ()): fault for p in PARTS})
    entries = []
    for c in contenders:
        entries.append(_entry(c, "designed", {}, done, robot, None))
        tuning = tunings.get(c.ref)
        if tuning is not None:
            value = tuning.get("value") if tuning["ok"] else None
            options = value["best_options"] if value and not value["best_is_designed"] else {}
            entries.append(_entry(c, "tuned", options, done, robot, tuning))
    return {
        "robot": robot.source,
        "plant": robot.plant.name,
        "success_rule": SUCCESS_RULE,
        "score_rule": SCORE_RULE,
        "kinds": {k.name: k.title for k in KINDS},
        "seeds": {"noise": SEED, "tuning": TUNING_SEED},
        "size": size.to_dict(),
        "limits": {"step_s": step_limit_s, "run_s": run_limit_s},
        # the wall time of every unit when it was computed (stored ones included), s
        "unit_seconds": sum(r.get("seconds", 0.0) for r in results + results2),
        "entries": entries,
    }


def _options_key(options: dict) -> tuple:
    return tuple(sorted(options.items()))


def _run_tasks(tasks: list, store, mapper, bar) -> list:
    results = [None] * len(tasks)
    todo = []
    for i, task in enumerate(tasks):
        saved = None if store is None else store.get(_key(task))
        if saved is not None:
            results[i] = saved
            bar.update(f"{Contender(task['ref']).name} {task['part']} (stored)")
        else:
            todo.append(i)
    for j, result in mapper(compute_unit, [tasks[i] for i in todo]):
        i = todo[j]
        results[i] = result
        if store is not None:
            store.put(_key(tasks[i]), result)
        bar.update(f"{Contender(tasks[i]['ref']).name} {tasks[i]['part']}")
    return results


def _entry(c: Contender, variant: str, options: dict, done: dict, robot: Robot, tuning) -> dict:
    parts = {p: done[(c.ref, p, _options_key(options))] for p in PARTS}
    entry = {
        "controller": c.name,
        "variant": variant,
        "robot": robot.source,
        "plant": robot.plant.name,
        "options": options,
    }
    if tuning is not None:
        entry["tuning"] = tuning["value"] if tuning["ok"] else {"error": tuning["error"]}
    errors = [r["error"] for r in parts.values() if not r["ok"]]
    if errors:
        return {**entry, "error": errors[0], "robustness_score": None}
    kinds = {p: parts[p]["value"] for p in KIND_NAMES}
    scores = {k: v["score"] for k, v in kinds.items()}
    applicable = [s for s in scores.values() if s is not None]
    nominal = parts["nominal"]["value"]
    entry.update(
        {
            "rule": None if c.plugin else get_entrant(c.ref).rule,
            "design": nominal.pop("design", None),
            "robustness_score": sum(applicable) / len(applicable) if applicable else math.nan,
            "scores": scores,
            "grids": kinds,
            "nominal": nominal,
            "step_time_s": parts["cost"]["value"],
        }
    )
    return entry


def entry_line(entry: dict) -> str:
    """One line of the leaderboard, or the entrant's error."""
    name = f"{entry['controller']} ({entry['variant']})"
    if entry.get("error"):
        return f"{name}: {entry['error']}"
    scores = " ".join(
        f"{k}={'n/a' if v is None else f'{v:.2f}'}" for k, v in entry["scores"].items()
    )
    reach = entry["nominal"]["unlimited"]["reach_deg"]
    step = entry["step_time_s"]["python"]
    return (
        f"{name}: robustness {entry['robustness_score']:.3f} | {scores} | reach "
        f"{reach:.1f} deg | step {step * 1e6:.1f} us (Python)"
    )
