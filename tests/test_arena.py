"""The arena's protocol: the success rule, a plug-in that wraps the built-in LQR scores
exactly as the built-in LQR, a law of zero torque scores 0, misbehaving plug-ins are one
line each while the arena goes on, the tuning search is seeded and reported, and a stored
arena resumes without recomputing."""

from __future__ import annotations

import json
import math
import re
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from twr.arena import QUICK, run_arena
from twr.arena.cost import step_times
from twr.arena.entrants import _LOG_SCALE, design_lqr, entrants_of, get_entrant
from twr.arena.kinds import KIND_NAMES
from twr.arena.plugins import Guarded, PluginFault
from twr.arena.protocol import outcome
from twr.arena.run import PARTS, serial_mapper
from twr.arena.runs import Setup
from twr.arena.store import UnitStore
from twr.arena.tuning import TUNING_SEED, tune
from twr.cli import main
from twr.robot import robot_preset
from twr.sim.loop import SimStatus
from twr.util.serialise import dumps

ROOT = Path(__file__).resolve().parents[1]
#: The smallest arena that still runs every kind: 1 s runs, a scan of 2 starts, 5 timed calls,
#: the first value of each kind's quick grid.
TINY = replace(
    QUICK, horizon_s=1.0, reach_scan=2, start_fractions=(1.0,), cost_calls=5, grid_values=1
)
ROBOT = robot_preset("hobby").on("reaction")

ZERO = """
import numpy as np
class Zero:
    def __init__(self, params, plant):
        pass
    def __call__(self, state, speed_ref=0.0):
        return np.zeros(np.shape(state)[:-1])
"""
BAD = {
    "Raises": ("raise RuntimeError('no gains\\nsecond line')", "raised RuntimeError: no gains"),
    "Nan": ("return np.full(np.shape(state)[:-1], np.nan)", "returned a non-finite torque"),
    "Shape": ("return np.zeros(3)", "returned a torque of shape (3,)"),
    "Slow": ("time.sleep(3.0); return np.zeros(np.shape(state)[:-1])", "per-step limit 1 s"),
}


def _example() -> str:
    """The plug-in example of docs/arena.md."""
    text = (ROOT / "docs" / "arena.md").read_text()
    block = text.split("<!-- plugin-example -->", 1)[1]
    return re.search(r"```python\n(.*?)```", block, re.S).group(1)


def _bad_file(cls: str, body: str) -> str:
    return (
        "import time\nimport numpy as np\n"
        f"class {cls}:\n    def __init__(self, params, plant):\n        pass\n"
        f"    def __call__(self, state, speed_ref=0.0):\n        {body}\n"
    )


@pytest.fixture(scope="module")
def arena(tmp_path_factory):
    folder = tmp_path_factory.mktemp("plugins")
    (folder / "my_law.py").write_text(_example())
    (folder / "zero.py").write_text(ZERO)
    for cls, (body, _) in BAD.items():
        (folder / f"{cls.lower()}.py").write_text(_bad_file(cls, body))
    plugins = [f"{folder / 'my_law.py'}:MyLQR", f"{folder / 'zero.py'}:Zero"]
    plugins += [f"{folder / (c.lower() + '.py')}:{c}" for c in BAD]
    # the default per-step limit, 1 s: far above a call's 0.1 ms, so a busy host cannot trip it
    result = run_arena(["lqr", *plugins], ROBOT, TINY, tune_laws=False, progress=False)
    return {e["controller"]: e for e in result["entries"]}, result


def test_success_is_completed_and_settled_in_its_band():
    inside = [0.0, 0.09, math.radians(1.9), 0.0]
    assert outcome(SimStatus.COMPLETED, inside) == "success"
    assert outcome(SimStatus.COMPLETED, [0.0, 0.11, 0.0, 0.0]) == "unsettled"
    assert outcome(SimStatus.COMPLETED, [0.0, 0.0, math.radians(2.1), 0.0]) == "unsettled"
    assert outcome(SimStatus.FELL, inside) == "fell"
    assert outcome(SimStatus.NUMERICAL, inside) == "numerical"  # never a fall


def test_a_plugin_wrapping_the_lqr_scores_exactly_as_the_lqr(arena):
    entries, _ = arena
    builtin, mine = entries["lqr"], entries["MyLQR (my_law.py)"]
    assert mine["scores"] == builtin["scores"]
    assert mine["robustness_score"] == builtin["robustness_score"]
    for kind in KIND_NAMES:
        assert mine["grids"][kind]["outcomes"] == builtin["grids"][kind]["outcomes"]
    for limit in ("unlimited", "limited"):
        a, b = mine["nominal"][limit], builtin["nominal"][limit]
        assert a["reach_deg"] == b["reach_deg"]
        for row_a, row_b in zip(a["starts"], b["starts"], strict=True):
            assert row_a["outcome"] == row_b["outcome"]
            # the built-in ran on the C engine, the plug-in on numpy: the same operations
            assert row_a["torque_energy_N2m2s"] == pytest.approx(row_b["torque_energy_N2m2s"],
                                                                 rel=1e-9)  # fmt: skip
    # the LQR succeeds somewhere: the equality is not that of two zeros
    assert builtin["robustness_score"] > 0.5
    assert builtin["step_time_s"]["c"] is not None and mine["step_time_s"]["c"] is None


def test_a_law_of_zero_torque_scores_zero(arena):
    zero = arena[0]["Zero (zero.py)"]
    assert zero["robustness_score"] == 0.0
    assert set(zero["scores"].values()) == {0.0}
    assert zero["nominal"]["unlimited"]["reach_deg"] == 0.0


@pytest.mark.parametrize("cls", sorted(BAD))
def test_a_misbehaving_plugin_is_one_line_and_the_arena_goes_on(arena, cls):
    entries, result = arena
    entry = entries[f"{cls} ({cls.lower()}.py)"]
    assert BAD[cls][1] in entry["error"] and "\n" not in entry["error"]
    assert entry["robustness_score"] is None
    assert len(result["entries"]) == 3 + len(BAD)  # every contender has its entry


def test_the_grids_and_rules_are_in_the_result(arena):
    entries, result = arena
    assert "success" in result["success_rule"] and "mean" in result["score_rule"]
    lqr = entries["lqr"]
    for kind in KIND_NAMES:
        grid = lqr["grids"][kind]
        assert len(grid["labels"]) == len(grid["outcomes"]) == len(grid["points"])
        assert lqr["scores"][kind] == sum(o == "success" for o in grid["outcomes"]) / len(
            grid["outcomes"]
        )
    assert lqr["robustness_score"] == pytest.approx(np.mean(list(lqr["scores"].values())))


def test_tuning_is_seeded_and_reports_its_budget():
    size = replace(TINY, tuning_candidates=3)
    setup = Setup(ROBOT, ROBOT.plant, size)
    entrant = get_entrant("lqr")

    def build(options):
        return entrant.design(ROBOT.params, ROBOT.plant, **options)

    first = tune(entrant, setup, build)
    assert (first["seed"], first["candidates"]) == (TUNING_SEED, 3)
    assert first["runs"] == 3 * len(size.tuning_starts_deg)
    assert first["best_cost_s"] <= first["designed_cost_s"]  # the rule's design is a candidate
    assert set(first["best_options"]) <= set(entrant.tunables)
    assert tune(entrant, setup, build) == first  # seeded: the same search again


def test_a_stored_arena_resumes_without_recomputing(tmp_path):
    (tmp_path / "zero.py").write_text(ZERO)
    contenders = [f"{tmp_path / 'zero.py'}:Zero"]
    out = tmp_path / "arena"
    first = run_arena(contenders, ROBOT, TINY, out=out, progress=False)
    assert len(list((out / "units").glob("*.json"))) == len(PARTS)

    def refuse(fn, tasks):
        assert not tasks, "a stored unit was computed again"
        return iter(())

    again = run_arena(contenders, ROBOT, TINY, out=out, resume=True, mapper=refuse, progress=False)
    assert dumps(again["entries"]) == dumps(first["entries"])  # NaN as null on both sides
    with pytest.raises(ValueError, match="give --resume"):
        run_arena(contenders, ROBOT, TINY, out=out, progress=False)
    # an edited plug-in is another law: its units run again
    (tmp_path / "zero.py").write_text(ZERO + "# edited\n")
    computed = []

    def counting(fn, tasks):
        computed.extend(tasks)
        return serial_mapper(fn, tasks)

    run_arena(contenders, ROBOT, TINY, out=out, resume=True, mapper=counting, progress=False)
    assert len(computed) == len(PARTS)
    with pytest.raises(ValueError, match="another setup"):
        run_arena(contenders, ROBOT, replace(TINY, horizon_s=2.0), out=out, progress=False)


def test_twr_arena_command_line(tmp_path, capsys):
    (tmp_path / "zero.py").write_text(ZERO)
    argv = ["arena", "--quick", "--robot", "hobby", "--entrants", "none", "--controller",
            f"{tmp_path / 'zero.py'}:Zero", "--no-tune", "--json", "--no-progress"]  # fmt: skip
    assert main(argv) == 0
    entry = json.loads(capsys.readouterr().out)["entries"][0]
    for key in ("controller", "robot", "plant", "robustness_score", "scores", "nominal",
                "step_time_s"):  # fmt: skip
        assert key in entry
    assert entry["robot"] == "preset hobby" and entry["plant"] == "paper"
    for bad, message in (
        (["--robot", "nowhere"], "--robot must be one of"),
        (["--controller", "law.txt:X"], "--controller must be FILE.py:Class"),
        (["--entrants", "pid"], "--entrants must be names of"),
        (["--resume"], "--resume needs --out"),
    ):
        assert main(["arena", "--quick", *bad]) == 2
        err = capsys.readouterr().err
        assert message in err and err.count("\n") == 1


def test_a_run_that_spends_too_long_in_a_plugin_is_cut_off():
    class Dawdles:
        def __call__(self, state, speed_ref=0.0):
            time.sleep(0.02)
            return np.zeros(np.shape(state)[:-1])

    law = Guarded(Dawdles(), "Dawdles (d.py)", step_limit_s=1.0, run_limit_s=0.1)
    law.start_run()
    with pytest.raises(PluginFault, match=r"^Dawdles \(d.py\): one run took more than the per-run"):
        for _ in range(100):
            law(np.zeros((1, 4)))
    law.start_run()  # a new run has its own budget
    assert law(np.zeros((2, 4))).torque.shape == (2,)


def test_a_registry_of_design_functions_joins_the_arena():
    joined = entrants_of({"lqr-again": design_lqr}, {"lqr-again": {"q_speed_scale": _LOG_SCALE}})
    entrant = joined["lqr-again"]
    assert entrant.rule == design_lqr.__doc__.strip().splitlines()[0]
    assert entrant.tunables == {"q_speed_scale": _LOG_SCALE}
    ctrl = entrant.design(ROBOT.params, ROBOT.plant)
    assert np.array_equal(ctrl.K, get_entrant("lqr").design(ROBOT.params, ROBOT.plant).K)
    assert entrants_of({"x": design_lqr})["x"].tunables == {}  # no options: not tuned


def test_units_on_dask_are_the_units_here(tmp_path):
    pytest.importorskip("distributed")
    from twr.arena.run import _task_base, compute_unit
    from twr.cli.arena_cmd import _dask_mapper
    from twr.interop.sweep.run import open_client

    (tmp_path / "zero.py").write_text(ZERO)
    base = _task_base(ROBOT, TINY, 1.0, 60.0)
    tasks = [{**base, "ref": f"{tmp_path / 'zero.py'}:Zero", "part": p, "options": {}}
             for p in ("delay",)]  # fmt: skip
    client, cluster = open_client("threads", 2)
    try:
        there = dict(_dask_mapper(client)(compute_unit, tasks))
    finally:
        client.close()
        cluster.close()
    for i, task in enumerate(tasks):
        here = compute_unit(task)
        assert there[i]["ok"] and there[i]["value"] == here["value"]


def test_a_plugin_is_timed_without_its_guard_and_a_late_failure_is_one_line():
    class Tires:
        calls = 0

        def __call__(self, state, speed_ref=0.0):
            self.calls += 1
            if self.calls > 5:
                raise RuntimeError("tired\nof it")
            return np.zeros(np.shape(state)[:-1])

    with pytest.raises(PluginFault, match=r"^Tires \(t.py\): raised RuntimeError: tired$"):
        step_times(Guarded(Tires(), "Tires (t.py)", 1.0, 60.0), 50)
    timed = step_times(Guarded(lambda s, r=0.0: np.zeros(np.shape(s)[:-1]), "L", 1.0, 60.0), 7)
    assert timed["calls"] == 7 and timed["c"] is None  # the time itself is never asserted


def test_a_stored_unit_keeps_not_applicable_as_none(tmp_path):
    store = UnitStore(tmp_path, {"setup": 1}, resume=False)
    store.put({"ref": "x"}, {"ok": True, "value": {"score": None, "t": math.nan}})
    assert store.get({"ref": "x"}) == {"ok": True, "value": {"score": None, "t": None}}


def test_experiment_a_reads_a_cached_result_whose_nulls_are_nan():
    """A cached result reads every null back as NaN: a kind that does not apply and an entry
    whose law failed stay out of the standing and the figures."""
    from twr.experiments import ExperimentResult
    from twr.experiments.arena import caption, plot, standing

    def entry(name, score, kinds):
        grids = {k: {"score": math.nan, "not_applicable": "no motor"} for k in KIND_NAMES}
        grids.update({k: {"score": 1.0, "labels": ["a"], "outcomes": ["success"]} for k in kinds})
        return {"controller": name, "variant": "designed", "robustness_score": score,
                "scores": {k: grids[k]["score"] for k in KIND_NAMES}, "grids": grids}  # fmt: skip

    arena = {"entries": [entry("lqr", 1.0, ["delay"]), entry("lfb-paper", 1.0, ["model"]),
                         {"controller": "Bad (b.py)", "variant": "designed", "error": "raised",
                          "robustness_score": math.nan}]}  # fmt: skip
    stand = standing(arena)
    assert stand["entries"] == 2 and stand["best"] == ["lqr (designed)", "lfb-paper (designed)"]
    assert stand["lfb-paper (designed)"]["rank"] == 1  # a tie shares the rank
    key = "hobby on paper"
    m = {
        "arenas": [arena],
        "leaderboard": {key: {}},
        "score_rule": "mean",
        "success_rule": "ok",
        "size": {"horizon_s": 1.0},
        "lfb_standing": {key: stand},
    }
    figures = plot(ExperimentResult("A", m, {}))
    assert [f for f, _, _ in figures] == ["a_leaderboard.png", "a_radar_0.png", "a_curves_0.png"]
    assert "nan" not in caption(m)
