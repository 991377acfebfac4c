"""Long C rollouts run in chunks of whole sampling periods: the result equals one call bit for
bit, every call into C is bounded in work, and an interrupt between chunks stops the run (so
Ctrl-C is handled within a chunk, a third of a second at the slowest measured rate)."""

from __future__ import annotations

import math

import numpy as np
import pytest

import twr
import twr.sim.chunking as chunking
from tolerances import CHUNKED_STEP_METRICS
from twr.design import design_lfb
from twr.sim.c import binding as cengine
from twr.sim.stepmetrics import FIELDS

P = twr.preset("paper")
LFB = twr.LFBController(P, design_lfb(P, math.radians(70)))
LQR = twr.LQRController.lqr(P)
# members that complete, fall early, fall late, start non-finite, blow up at a stage
X0 = np.array(
    [
        [0.0, 0.0, 0.3, 0.0],
        [0.0, 0.0, 1.5, 3.0],
        [0.0, 0.5, 0.9, 0.5],
        [math.nan, 0.0, 0.0, 0.0],
        [0.0, 0.0, 0.1, 1e200],
    ]
)


def _batch(ctrl, hold, every, limit=None):
    return cengine.rk4_batch(
        X0, 1e-3, 997, every, params=P, controller=ctrl, speed_ref=0.2,
        torque_limit=limit, hold_steps=hold, fall_angle=math.pi / 2,
    )  # fmt: skip


@pytest.mark.parametrize("ctrl", [LFB, LQR], ids=["lfb", "lqr"])
@pytest.mark.parametrize(
    ("hold", "every", "limit"), [(None, 1, None), (None, 3, 40.0), (5, 2, None)]
)
def test_a_chunked_rollout_equals_one_call(monkeypatch, ctrl, hold, every, limit):
    whole = _batch(ctrl, hold, every, limit)  # 997 steps x 5 members: one chunk
    monkeypatch.setattr(chunking, "CHUNK_WORK", 5 * 7)  # chunks of a few steps
    calls = []
    real = cengine._run
    monkeypatch.setattr(cengine, "_run", lambda *a: calls.append(a[1].n_steps) or real(*a))
    parts = _batch(ctrl, hold, every, limit)
    assert len(calls) > 20
    for a, b in zip(whole[:6], parts[:6], strict=True):
        np.testing.assert_array_equal(a, b)
    _same_metrics(whole[6], parts[6])


def _same_metrics(whole, parts):
    assert whole.keys() == parts.keys() == set(FIELDS)
    for key in FIELDS:
        np.testing.assert_allclose(parts[key], whole[key], rtol=CHUNKED_STEP_METRICS, err_msg=key)


def _settling_batch(threads, scalar):
    """10 s of members that settle (both overshoot upright from 0.3 rad) and one that falls,
    under the LFB and a sampled, saturated LQR, recorded every 50 steps."""
    x0 = np.array([[0.0, 0.0, 0.3, 0.0], [0.0, 0.0, 1.5, 3.0], [0.0, 0.3, -0.2, 0.5]])
    out = {}
    for name, ctrl, hold, limit in [("lfb", LFB, None, None), ("lqr", LQR, 4, 60.0)]:
        out[name] = cengine.rk4_batch(
            x0, 1e-3, 10_000, 50, params=P, controller=ctrl, speed_ref=0.0,
            torque_limit=limit, hold_steps=hold, fall_angle=math.pi / 2, threads=threads,
            scalar=scalar,
        )[6]  # fmt: skip
    return out


@pytest.mark.parametrize(
    ("threads", "scalar"), [(1, False), (2, False), (1, True)], ids=["lanes", "threads", "scalar"]
)
def test_step_metrics_of_a_run_in_many_chunks_equal_one_call(monkeypatch, threads, scalar):
    whole = _settling_batch(threads, scalar)  # 10000 steps x 3 members: one chunk
    for m in whole.values():  # what the carry must continue: settling times, overshoot, a fall
        assert np.all(m["settling_time_pitch_s"][[0, 2]] > 1.0)
        assert np.all(m["settling_time_speed_s"][[0, 2]] > 4.0)
        assert m["pitch_past_upright_rad"][0] > 0.01 and m["span_s"][0] == 10.0
        assert m["span_s"][1] < 0.1
    calls = []
    real = cengine._run
    monkeypatch.setattr(chunking, "CHUNK_WORK", 3 * 37)  # chunks of 37 to 50 steps
    monkeypatch.setattr(cengine, "_run", lambda *a: calls.append(a[1].n_steps) or real(*a))
    parts = _settling_batch(threads, scalar)
    assert len(calls) > 300
    for name in whole:
        _same_metrics(whole[name], parts[name])


def test_a_chunked_final_state_rollout_equals_one_call(monkeypatch):
    kw = dict(params=P, controller=LFB, t_final=2.0, control_period=0.01, speed_ref=0.1)
    whole = cengine.rollout_final(X0, **kw)
    monkeypatch.setattr(chunking, "CHUNK_WORK", 5 * 30)
    for a, b in zip(whole, cengine.rollout_final(X0, **kw), strict=True):
        np.testing.assert_array_equal(a, b)


def test_every_call_into_c_is_bounded_and_an_interrupt_stops_the_run(monkeypatch):
    calls = []
    real = cengine._run

    def run(x, cfg, *rest):
        calls.append(len(x) * cfg.n_steps)
        if len(calls) == 3:
            raise KeyboardInterrupt  # what Python raises at the end of a call after Ctrl-C
        return real(x, cfg, *rest)

    monkeypatch.setattr(cengine, "_run", run)
    with pytest.raises(KeyboardInterrupt):
        twr.simulate(params=P, controller=LQR, initial_state=[0, 0, 0.1, 0], t_final=1e4,
                     record_every=10**6, engine="c")  # fmt: skip
    assert len(calls) == 3 and max(calls) <= chunking.CHUNK_WORK


def test_the_command_line_reports_an_interrupt_on_one_line(monkeypatch, capsys):
    from twr.cli import main

    def interrupted(*args):
        raise KeyboardInterrupt

    monkeypatch.setattr(cengine, "_run", interrupted)
    code = main(["simulate", "--controller", "lqr", "--pitch0", "5", "--t-final", "1"])
    assert code == 130 and capsys.readouterr().err == "twr simulate: interrupted\n"
