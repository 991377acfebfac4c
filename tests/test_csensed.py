"""The C engine's sampled loop with the hardware (twr_rollout_sensed) against the numpy engine:
noise and delay, instruments through either estimator, DC motors, on both plants and for the
three C laws; the same seed gives the same noisy, delayed, estimated trajectory."""

import importlib.util
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from test_cengine import assert_same
from tolerances import C_VS_PYTHON, ENCODER_C_VS_PYTHON, ESTIMATED_C_VS_PYTHON, ROLLOUT_GROWTH
from twr import LFBController, LQRController, SimStatus, preset, simulate
from twr.controllers.lfb_reaction import LFBReactionController, design_lfb_reaction
from twr.design import design_lfb
from twr.hardware.estimators import ComplementaryFilter, KalmanFilter
from twr.hardware.instruments import INSTRUMENT_PRESETS
from twr.hardware.motor import PRESET_MOTORS
from twr.hardware.sensing import SensorModel
from twr.sim.batching import RobotBatch
from twr.sim.c import binding as cengine
from twr.sim.engines import libtwr, libtwr_sensed
from twr.sim.engines.libtwr_sensed import run_sensed
from twr.sim.loop import LoopSpec

pytestmark = pytest.mark.skipif(not cengine.available(), reason="the C engine is not built")

P, H = preset("paper"), preset("hobby")
LFB = LFBController(P, design_lfb(P, math.radians(60.0)))
LQR = LQRController.lqr(P, q=(1.0, 1e4, 1.0), r=1e-2)
REACTION = LFBReactionController(P, design_lfb_reaction(P, math.radians(89.0)))
HOBBY_LFB = LFBController(H, design_lfb(H, math.radians(60.0)))
NOISE = (0.0, 0.05, math.radians(0.5), math.radians(5.0))
STARTS = [[0.0, 0.0, math.radians(d), 0.0] for d in (2.0, 10.0, 30.0, 55.0)]
HOBBY_STARTS = [[0.0, 0.0, math.radians(d), 0.0] for d in (2.0, 5.0, 10.0, 20.0)]
MOTOR = PRESET_MOTORS["hobby"]
IMU = replace(INSTRUMENT_PRESETS["mpu6050"], seed=1)
#: The same instruments with encoders that read the angle exactly.
EXACT_ENCODERS = replace(IMU, encoder=replace(IMU.encoder, counts_per_rev=0))


def both(**kw):
    a = simulate(engine="numpy", **kw)
    b = simulate(engine="c", **kw)
    assert a.meta["engine"] == "numpy" and b.meta["engine"] == "c"
    return a, b


def assert_close(a, b, tol):
    """Equal statuses, end times, NaN patterns and flags; states, torques and step metrics
    within ``tol`` relative to max(1, |value|)."""
    np.testing.assert_array_equal(a.status, b.status)
    np.testing.assert_array_equal(a.end_time, b.end_time)
    np.testing.assert_array_equal(np.isnan(a.state), np.isnan(b.state))
    np.testing.assert_array_equal(a.saturated, b.saturated)
    pairs = [(a.state, b.state), (a.torque, b.torque)]
    pairs += [(a.step_metrics[k], b.step_metrics[k]) for k in a.step_metrics]
    for x, y in pairs:
        np.testing.assert_array_equal(np.isnan(x), np.isnan(y))
        # a friction demand is inf once the wheels lift off: the same steps on both engines
        np.testing.assert_array_equal(np.isinf(x), np.isinf(y))
        finite = np.isfinite(x)
        gap = np.abs(x[finite] - y[finite]) / np.maximum(1.0, np.abs(x[finite]))
        assert np.all(gap <= tol), f"max deviation {np.max(gap, initial=0.0)}"


CASES = [
    ("lfb", LFB, "paper"),
    ("lqr", LQR, "paper"),
    ("reaction-lfb", REACTION, "reaction"),
    ("lfb-on-reaction", LFB, "reaction"),
]


@pytest.mark.parametrize("delay", [0, 2])
@pytest.mark.parametrize("name, controller, plant", CASES, ids=[c[0] for c in CASES])
def test_the_noisy_delayed_loop_is_the_numpy_engines(name, controller, plant, delay):
    sensor = SensorModel(noise_std=NOISE, delay_periods=delay, seed=3)
    kw = dict(params=P, controller=controller, plant=plant, initial_state=STARTS, t_final=2.0)
    a, b = both(**kw, control_period=0.01, sensor=sensor, torque_limit=400.0)
    assert_same(a, b)
    assert_close(a, b, C_VS_PYTHON)
    # the noise reaches the law: the run differs from the noiseless one
    quiet = simulate(**kw, control_period=0.01, torque_limit=400.0, engine="c")
    assert np.nanmax(np.abs(quiet.state - b.state)) > 1e-4


def test_a_singular_output_ends_the_member_when_it_reaches_the_wheels():
    """The law's SINGULAR status travels down the delay line with its output: the member
    ends ``delay`` periods after the sample that was singular."""
    wide = LFBController(P, design_lfb(P, math.radians(60.0)), singular_guard=0.5)
    starts = [[0.0, 0.0, math.radians(d), 1.0] for d in (55.0, 58.0)]
    ends = {}
    for delay in (0, 3):
        sensor = SensorModel(noise_std=NOISE, delay_periods=delay, seed=5)
        kw = dict(params=P, controller=wide, initial_state=starts, t_final=1.0)
        a, b = both(**kw, control_period=0.01, sensor=sensor)
        assert_close(a, b, C_VS_PYTHON)
        assert np.all(b.status == SimStatus.SINGULAR)
        ends[delay] = b.end_time
    assert np.all(ends[3] >= ends[0] + 0.03 - 1e-12)


@pytest.mark.parametrize("motor", [None, MOTOR], ids=["ideal", "motors"])
@pytest.mark.parametrize("estimator", [KalmanFilter(), ComplementaryFilter()], ids=["kf", "cf"])
def test_the_estimated_loop_is_the_numpy_engines(estimator, motor):
    kw = dict(params=H, controller=HOBBY_LFB, initial_state=HOBBY_STARTS, t_final=3.0)
    a, b = both(
        **kw, control_period=0.005, instruments=EXACT_ENCODERS, estimator=estimator, motor=motor
    )
    assert_close(a, b, ESTIMATED_C_VS_PYTHON)


@pytest.mark.parametrize("estimator", [KalmanFilter(), ComplementaryFilter()], ids=["kf", "cf"])
def test_counting_encoders_agree_to_their_named_tolerance(estimator):
    kw = dict(params=H, controller=HOBBY_LFB, initial_state=HOBBY_STARTS, t_final=3.0)
    a, b = both(**kw, control_period=0.005, instruments=IMU, estimator=estimator, motor=MOTOR)
    assert_close(a, b, ENCODER_C_VS_PYTHON)


def test_a_delayed_estimated_loop_on_the_reaction_plant():
    kw = dict(params=H, controller=HOBBY_LFB, plant="reaction", initial_state=HOBBY_STARTS)
    a, b = both(
        **kw,
        t_final=2.0,
        control_period=0.005,
        instruments=EXACT_ENCODERS,
        estimator=KalmanFilter(),
        sensor=SensorModel(delay_periods=1),
    )
    assert np.all(a.status == SimStatus.COMPLETED)
    assert_close(a, b, ESTIMATED_C_VS_PYTHON)


@pytest.mark.parametrize("inductance", [0.0, 1e-3], ids=["instant", "inductive"])
@pytest.mark.parametrize("period", [None, 0.005], ids=["continuous", "sampled"])
def test_the_motor_loop_is_the_numpy_engines(period, inductance):
    motor = MOTOR.replace(inductance=inductance)
    starts = HOBBY_STARTS + [[0.0, 0.0, math.radians(35.0), 0.0]]
    kw = dict(params=H, controller=HOBBY_LFB, initial_state=starts, t_final=3.0)
    a, b = both(**kw, control_period=period, motor=motor)
    assert a.saturated.any()  # the supply or the current limit is reached
    assert_close(a, b, C_VS_PYTHON)


def test_the_c_engine_refuses_only_what_it_lacks():
    class OwnFilter(ComplementaryFilter):
        pass

    assert libtwr.unsupported(LFB, "paper", KalmanFilter()) == ""
    assert "OwnFilter" in libtwr.unsupported(LFB, estimator=OwnFilter())


def _blocks(text):
    """(config-through-case records) of each block of sensed_rollout.txt."""
    blocks, current = [], None
    for line in text.splitlines():
        if line.startswith("robot"):
            current = []
            blocks.append(current)
        if current is not None and line.strip() and not line.startswith("#"):
            current.append(line.split())
    return blocks


def test_the_shared_vectors_hold_the_numbers_the_engines_draw():
    """sensed_rollout.txt's random numbers are those the C engine is handed (the numpy
    engine's own draws), and the C engine through its binding gives the file's ends."""
    root = Path(__file__).resolve().parents[1]
    spec_ = importlib.util.spec_from_file_location("gen_vectors", root / "tools" / "gen_vectors.py")
    gen = importlib.util.module_from_spec(spec_)
    spec_.loader.exec_module(gen)
    blocks = _blocks((root / "tests" / "vectors" / "sensed_rollout.txt").read_text())
    runs = gen.sensed_runs()
    assert len(blocks) == len(runs) == 6
    for block, run in zip(blocks, runs, strict=True):
        run = dict(run)
        starts = run.pop("starts")
        numbers = [r for r in block if r[0] in ("noise", "draw")]
        if run.get("estimator") is not None:
            period = run["control_period"]
            n_samples = int(round(run["t_final"] / 1e-3)) // int(round(period / 1e-3)) + 1
            drawn = run["instruments"].draws(len(starts), n_samples, period)
            assert np.array_equal(np.array([r[1:] for r in numbers], float), drawn.reshape(-1, 4))
        spec = LoopSpec(**run, dt=1e-3)
        _, states, _, _, status, end_time, _ = run_sensed(np.array(starts), spec)
        cases = np.array([r[1:] for r in block if r[0] == "case"], float)
        np.testing.assert_array_equal(status, cases[:, 4])
        np.testing.assert_array_equal(np.round(end_time / 1e-3), cases[:, 5])
        final = states[np.arange(len(starts)), cases[:, 5].astype(int)]
        gap = np.abs(final - cases[:, 6:]) / np.maximum(1.0, np.abs(cases[:, 6:]))
        assert np.max(gap) <= C_VS_PYTHON * ROLLOUT_GROWTH


def test_a_position_lqr_needs_a_zero_reference_on_the_sensed_loop_too():
    held = LQRController(P, [1.0, 10.0, 300.0, 30.0], include_position=True)
    kw = dict(params=P, controller=held, initial_state=STARTS[0], t_final=0.1)
    with pytest.raises(ValueError, match="position feedback needs speed_ref = 0"):
        simulate(**kw, control_period=0.01, sensor=SensorModel(delay_periods=1), speed_ref=0.5)


def test_a_batch_of_plants_runs_on_the_numpy_engine():
    plants = RobotBatch.of([P, P.replace(M=40.0)])
    kw = dict(params=plants, controller=LFB, initial_state=STARTS[:2], t_final=0.1)
    kw.update(control_period=0.01, sensor=SensorModel(NOISE, 1, 2))
    assert simulate(**kw).meta["engine"] == "numpy"
    with pytest.raises(ValueError, match="engine='c' runs one robot"):
        simulate(**kw, engine="c")


def test_a_run_cut_into_calls_of_whole_members_is_the_same_run(monkeypatch):
    kw = dict(params=H, controller=HOBBY_LFB, initial_state=HOBBY_STARTS, t_final=0.5)
    kw.update(control_period=0.005, instruments=IMU, estimator=KalmanFilter(), motor=MOTOR)
    whole = simulate(**kw, engine="c")
    monkeypatch.setattr(libtwr_sensed, "CALL_STEPS", 600)  # one member per call
    cut = simulate(**kw, engine="c")
    np.testing.assert_array_equal(cut.state, whole.state)
    np.testing.assert_array_equal(cut.torque, whole.torque)
    for key in whole.step_metrics:
        np.testing.assert_array_equal(cut.step_metrics[key], whole.step_metrics[key])


LANE_CASES = {
    "kalman-motor-reaction": dict(
        plant="reaction", control_period=0.005, instruments=IMU, estimator=KalmanFilter()
    ),
    "complementary-delay": dict(
        control_period=0.005,
        instruments=EXACT_ENCODERS,
        estimator=ComplementaryFilter(),
        sensor=SensorModel(delay_periods=2),
    ),
    "noise-delay": dict(
        control_period=0.005, sensor=SensorModel(noise_std=NOISE, delay_periods=1, seed=2)
    ),
    "continuous-motor": dict(control_period=None),
}


@pytest.mark.parametrize("case", list(LANE_CASES), ids=list(LANE_CASES))
def test_the_lanes_give_the_plain_loops_bits(case):
    """twr_rollout_sensed (members in lanes, compiled as the extension is: -O3, the CPU's
    vector code) and twr_rollout_sensed_scalar (one member at a time) on more members than
    lanes, some of which fall: every output the same, bit for bit."""
    starts = [[0.0, 0.0, math.radians(d), 0.0] for d in np.linspace(-75.0, 75.0, 21)]
    spec = LoopSpec(
        params=H, controller=HOBBY_LFB, t_final=1.0, dt=1e-3, motor=MOTOR, **LANE_CASES[case]
    )
    lanes = run_sensed(np.array(starts), spec)
    plain = run_sensed(np.array(starts), spec, scalar=True)
    status = lanes[4]
    assert (status == SimStatus.COMPLETED).any() and (status != SimStatus.COMPLETED).any()
    for a, b in zip(lanes[1:6], plain[1:6], strict=True):
        np.testing.assert_array_equal(a, b)
    for key in lanes[6]:
        np.testing.assert_array_equal(lanes[6][key], plain[6][key], err_msg=key)
