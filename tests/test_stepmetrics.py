"""Metrics accumulated at every integration step (twr.sim.stepmetrics): independent of how often
a run is recorded on every engine, equal to the trapezoids of the run recorded at every step,
and, for a run that falls, taken over the span it lived."""

import math

import numpy as np
import pytest

from tolerances import C_VS_PYTHON, STEP_METRICS_RECORD, STEP_METRICS_VS_SAMPLES
from twr import LFBController, LQRController, preset, simulate
from twr.analysis.metrics import settling_time, summary
from twr.design import design_lfb
from twr.sim.c.binding import available
from twr.sim.stepmetrics import FIELDS, StepAccumulator, series_metrics

P = preset("paper")
ENGINES = [
    ("rk4", "numpy"),
    pytest.param("rk4", "c", marks=pytest.mark.skipif(not available(), reason="no libtwr")),
    ("reference", "auto"),
]
METRICS = ("ise_pitch_rad2s", "torque_energy_N2m2s", "peak_torque_Nm", "speed_rms_error_m_s",
           "overshoot_pitch_pct", "settling_time_pitch_s", "settling_time_speed_s")  # fmt: skip


def _run(method, engine, record_every, controller=None, pitch=10.0, **kw):
    ctrl = controller or LQRController.lqr(P)
    args = dict(t_final=6.0, dt=2e-3, speed_ref=0.3) | kw
    return simulate(params=P, controller=ctrl, initial_state=[0, 0, math.radians(pitch), 0],
                    record_every=record_every, method=method, engine=engine, **args)  # fmt: skip


def _same(a: dict, b: dict, rel: float):
    for k in a:
        if isinstance(a[k], float) and math.isnan(a[k]):
            assert math.isnan(b[k]), k
        elif isinstance(a[k], float):
            assert b[k] == pytest.approx(a[k], rel=rel, abs=1e-300), k


@pytest.mark.parametrize(("method", "engine"), ENGINES)
@pytest.mark.parametrize("period", [None, 0.01])
def test_metrics_do_not_depend_on_record_every(method, engine, period):
    fine, coarse = (_run(method, engine, r, control_period=period) for r in (1, 50))
    assert fine.step_metrics is not None and len(coarse.t) < len(fine.t) / 40
    _same(fine.step_metrics, coarse.step_metrics, STEP_METRICS_RECORD)
    _same(summary(fine), summary(coarse), STEP_METRICS_RECORD)
    assert math.isfinite(summary(coarse)["settling_time_pitch_s"])  # the run settles


@pytest.mark.parametrize(("method", "engine"), ENGINES)
def test_metrics_equal_the_trapezoids_of_every_step(method, engine):
    traj = _run(method, engine, 1)
    stepped = summary(traj)
    traj.step_metrics = None  # the same trajectory measured from its samples
    sampled = summary(traj)
    assert {k: stepped[k] for k in METRICS} == pytest.approx(
        {k: sampled[k] for k in METRICS}, rel=STEP_METRICS_VS_SAMPLES
    )


def test_motors_count_the_torque_they_apply_not_the_voltage():
    """The numpy engine's held command is then the driver's voltage; the samples show the
    motors' torque, and the step metrics must count the same torque."""
    from twr.hardware.motor import PRESET_MOTORS

    hobby, motor = preset("hobby"), PRESET_MOTORS["hobby"]
    ctrl = LQRController.lqr(hobby)
    traj = simulate(params=hobby, controller=ctrl, initial_state=[0, 0, 0.2, 0], t_final=3.0,
                    dt=1e-3, control_period=5e-3, motor=motor, engine="numpy")  # fmt: skip
    stepped = summary(traj)
    traj.step_metrics = None
    sampled = summary(traj)
    assert {k: stepped[k] for k in METRICS} == pytest.approx(
        {k: sampled[k] for k in METRICS}, rel=STEP_METRICS_VS_SAMPLES, nan_ok=True
    )
    assert stepped["peak_torque_Nm"] != pytest.approx(motor.supply_voltage)


@pytest.mark.parametrize(("method", "engine"), ENGINES)
def test_a_falling_run_reports_its_metrics_over_the_span_it_lived(method, engine):
    lfb = LFBController(P, design_lfb(P, math.radians(86)))
    kw = dict(controller=lfb, pitch=85.0, torque_limit=200.0, t_final=4.0)
    coarse = _run(method, engine, 1000, **kw)  # ends before the second sample
    fine = _run(method, engine, 1, **kw)
    assert coarse.status == fine.status != 0
    assert np.isfinite(coarse.theta).sum() == 1
    m = coarse.step_metrics
    assert m["span_s"] == pytest.approx(coarse.end_time, abs=2e-3)
    assert m["ise_pitch_rad2s"] > 0 and m["torque_energy_N2m2s"] > 0 and m["peak_speed_m_s"] > 0
    _same(fine.step_metrics, m, STEP_METRICS_RECORD)
    # the torque saturates at the 200 N m limit over the whole short life
    assert summary(coarse)["peak_torque_Nm"] == 200.0
    assert 0 < summary(coarse)["torque_energy_N2m2s"] <= 200.0**2 * m["span_s"]


def test_c_engine_accumulates_as_numpy_does():
    if not available():
        pytest.skip("libtwr is not built (make venv builds it)")
    lfb = LFBController(P, design_lfb(P, math.radians(60)))
    for kw in ({}, dict(control_period=0.01), dict(pitch=85.0, torque_limit=200.0)):
        n, c = (_run("rk4", e, 7, controller=lfb, **kw).step_metrics for e in ("numpy", "c"))
        # a rise of V is a difference of two values of V: it carries their rounding
        rise_n, rise_c = n.pop("lyapunov_max_rise"), c.pop("lyapunov_max_rise")
        v_max = n["lyapunov_max_ratio"] * lfb.lyapunov(
            [0, 0, math.radians(kw.get("pitch", 10)), 0], 0.3
        )
        assert abs(rise_n - rise_c) < C_VS_PYTHON * v_max
        _same(n, c, C_VS_PYTHON)


def test_the_series_equals_the_accumulator_and_the_band_follows_the_peak():
    rng = np.random.default_rng(3)
    t = np.arange(200) * 0.1
    states = rng.normal(size=(200, 4)) * np.exp(-t)[:, None]
    states[:, 1] = 0.5 + t * np.exp(-t)  # starts on the reference: band from the largest error
    torques = rng.normal(size=200)
    torques[-1] = np.nan
    acc = StepAccumulator(1, speed_ref=0.5)
    for k in range(200):
        acc.add(t[k], np.array([True]), states[k : k + 1], torques[k : k + 1])
    series = series_metrics(t, states, torques, 0.5)
    got = {k: float(v[0]) for k, v in acc.result().items()}
    assert set(got) == set(FIELDS)
    _same(series, got, STEP_METRICS_VS_SAMPLES)
    assert got["settling_time_speed_s"] == settling_time(t, states[:, 1], 0.5) > 5.0


def test_lyapunov_and_contact_extrema_are_those_of_every_step():
    """Issue 21: the paper's law on the reaction plant from 85 degrees. Its V1 rises to 107
    times its start value; the largest rise between 50 ms samples said 23. The accumulated
    extrema of a run recorded every 50 ms are those of the run recorded at every step."""
    from twr.hardware.contact import contact_summary

    lfb = LFBController(P, design_lfb(P, math.radians(87)))
    args = dict(params=P, controller=lfb, initial_state=[0, 0, math.radians(85), 0],
                t_final=4.0, dt=2e-3, plant="reaction")  # fmt: skip
    coarse = simulate(record_every=25, **args)
    fine = simulate(record_every=1, **args)
    sm = coarse.step_metrics
    v = fine.lyapunov
    assert sm["lyapunov_max_ratio"] == pytest.approx(np.max(v) / v[0], rel=C_VS_PYTHON)
    assert sm["lyapunov_max_rise"] == pytest.approx(np.max(np.diff(v)), rel=1e-9)
    assert 100.0 < sm["lyapunov_max_ratio"] < 115.0
    # the old figure, the largest rise between 50 ms samples over V1(0), is another number
    assert np.max(np.diff(coarse.lyapunov)) / v[0] < 0.5 * sm["lyapunov_max_ratio"]
    contact = contact_summary(P, fine.t[:-1], fine.state[:-1], fine.torque[:-1], "reaction")
    assert sm["peak_friction_demand"] == pytest.approx(
        contact["peak_friction_demand"], rel=C_VS_PYTHON
    )
    assert sm["min_normal_force_N"] == pytest.approx(contact["min_normal_force_N"], rel=C_VS_PYTHON)
    assert math.isnan(sm["liftoff_time_s"]) and not contact["lifted_off"]


def test_the_absolute_speed_band_is_the_time_to_stay_within_it():
    """Beside the 2 % of the transient (0.88 m/s after C1's 44 m/s excursion from rest), the
    speed's settling in a 0.02 m/s band, accumulated at every step on both engines."""
    from twr.analysis.metrics import settling_time_speed
    from twr.design.matching import loop_settling_time
    from twr.sim.stepmetrics import SPEED_BAND_M_S

    lfb = LFBController(P, design_lfb(P, math.radians(60)))
    args = dict(controller=lfb, pitch=40.0, speed_ref=0.0, t_final=30.0)
    coarse, fine = (_run("rk4", "c", r, **args) for r in (50, 1))
    stepped = float(coarse.step_metrics["settling_time_speed_abs_s"])
    fine.step_metrics = None  # from the samples of the run recorded at every step
    assert stepped == pytest.approx(settling_time_speed(fine, absolute_m_s=SPEED_BAND_M_S))
    relative = settling_time_speed(coarse)
    assert math.isfinite(stepped) and math.isfinite(relative) and stepped > relative
    assert loop_settling_time(coarse, speed_band_m_s=SPEED_BAND_M_S) >= stepped


@pytest.mark.parametrize("engine", ["numpy", "c"])
def test_the_torque_variation_is_that_of_every_step(engine):
    """C3's smoothness measure: the sum of |T(k+1) - T(k)| over the steps, not the samples."""
    lfb = LFBController(P, design_lfb(P, math.radians(60)))
    args = dict(controller=lfb, pitch=30.0, t_final=2.0, torque_limit=300.0)
    coarse, fine = (_run("rk4", engine, r, **args) for r in (10, 1))
    torque = fine.torque[np.isfinite(fine.torque)]
    every_step = float(np.sum(np.abs(np.diff(torque))))
    assert coarse.step_metrics["torque_total_variation_Nm"] == pytest.approx(
        every_step, rel=C_VS_PYTHON
    )
