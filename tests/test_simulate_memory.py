"""A run's memory is estimated before it starts: a run that would not fit is refused with the
estimate and how to reduce it, instead of growing until the machine kills it."""

from __future__ import annotations

import importlib
import math
import re
import tracemalloc

import numpy as np
import pytest

import twr
from twr.cli import main
from twr.design import design_lfb
from twr.sim.loop import LoopSpec
from twr.sim.simulate import memory_estimate, simulate

simulate_module = importlib.import_module("twr.sim.simulate")  # twr.simulate is also the function
PARAMS = twr.preset("paper")
LFB = twr.LFBController(PARAMS, design_lfb(PARAMS, math.radians(70)))


@pytest.mark.parametrize(
    ("engine", "n", "t_final"), [("c", 1, 10.0), ("c", 16, 10.0), ("numpy", 400, 0.5)]
)
def test_the_estimate_covers_what_a_run_takes(engine, n, t_final):
    """Measured peak of the Python heap (numpy's arrays included) of one run, against the
    estimate: never below it, and not so far above that sensible runs are refused. (The
    numpy engine is slow under tracemalloc: a short run of a wide batch.)"""
    spec = LoopSpec(params=PARAMS, controller=LFB, t_final=t_final, dt=1e-3)
    x0 = np.tile([0.0, 0.0, 0.2, 0.0], (n, 1))
    tracemalloc.start()
    try:
        simulate(params=PARAMS, controller=LFB, initial_state=x0, t_final=t_final, engine=engine)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    estimate = memory_estimate(n, spec, engine)
    assert peak <= estimate <= 3 * peak, (peak, estimate)


@pytest.mark.parametrize("engine", ["c", "numpy"])
def test_the_estimate_covers_a_short_wide_batch(engine):
    """2 samples of many members: the per-member arrays, not the record, make the run (the
    estimate once said 3.2 GB where 1e7 members took 12 GB)."""
    n = 20000
    spec = LoopSpec(params=PARAMS, controller=LFB, t_final=1e-3, dt=1e-3)
    x0 = np.tile([0.0, 0.0, 0.2, 0.0], (n, 1))
    tracemalloc.start()
    try:
        simulate(params=PARAMS, controller=LFB, initial_state=x0, t_final=1e-3, dt=1e-3,
                 engine=engine)  # fmt: skip
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    estimate = memory_estimate(n, spec, engine)
    assert peak <= estimate <= 3 * peak, (peak, estimate)


def test_a_batch_too_wide_is_refused_naming_the_runs(monkeypatch):
    monkeypatch.setattr(simulate_module, "memory_limit", lambda: 10**8)
    x0 = np.zeros((10**5, 4))
    # 1e5 x (2 samples x 160 B + 1700 B): no engine keeps more than the record
    with pytest.raises(ValueError, match=r"initial_state holds 100000 runs, about 202 MB"):
        simulate(params=PARAMS, controller=LFB, initial_state=x0, t_final=1e-3, dt=1e-3)


def test_a_run_too_large_is_refused_before_it_starts():
    with pytest.raises(ValueError) as err:
        simulate(params=PARAMS, controller=LFB, initial_state=[0, 0, 0.2, 0], t_final=1e4, dt=1e-7)
    text = str(err.value)
    assert text.startswith("record_every = 1 keeps 1e+11 samples x 1 run(s), about 16 TB")
    assert "give record_every >=" in text and "shorter t_final" in text


@pytest.mark.parametrize("engine", ["numpy", "c"])
def test_the_suggested_record_every_fits(monkeypatch, engine):
    """A limit a third of the way into the record: the suggested record_every fits it (on the
    C engine beside its every-step run, which record_every does not shrink)."""
    spec = LoopSpec(params=PARAMS, controller=LFB, t_final=2.0)
    record = spec.n_records * simulate_module.BYTES_PER_SAMPLE
    limit = memory_estimate(1, spec, engine) - record + record // 3
    monkeypatch.setattr(simulate_module, "memory_limit", lambda: limit)
    run = dict(params=PARAMS, controller=LFB, initial_state=[0, 0, 0.2, 0], t_final=2.0)
    with pytest.raises(ValueError, match=r"give record_every >= (\d+)") as err:
        simulate(**run, engine=engine)
    every = int(re.search(r">= (\d+)", str(err.value)).group(1))
    traj = simulate(**run, engine=engine, record_every=every)
    assert traj.t[-1] <= 2.0 and len(traj.t) < 2001


def test_the_command_line_names_its_options(capsys):
    code = main(["simulate", "--controller", "lfb", "--pitch0", "5", "--t-final", "10000",
                 "--dt", "1e-6"])  # fmt: skip
    err = capsys.readouterr().err
    assert code == 2 and len(err.splitlines()) == 1
    assert "--record-every = 1 keeps 1e+10 samples" in err and "--t-final" in err
    assert "record_every" not in err and "t_final" not in err
