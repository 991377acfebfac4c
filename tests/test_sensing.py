"""Measurement noise and transport delay of a sampled loop (twr.hardware.sensing)."""

import math

import numpy as np
import pytest

from tolerances import RK4_VS_REFERENCE, SAME_FORMULA
from twr import LFBController, LQRController, SimStatus, preset, simulate
from twr.design import design_lfb
from twr.hardware.sensing import DelayLine, SensorModel

PARAMS = preset("paper")
LFB = LFBController(PARAMS, design_lfb(PARAMS, math.radians(60.0)))
LQR = LQRController.lqr(PARAMS, q=(1.0, 1e4, 1.0), r=1e-2)
START = [0.0, 0.0, math.radians(10.0), 0.0]
NOISE = (0.0, 0.05, math.radians(0.5), math.radians(5.0))


def _run(**kw):
    args = dict(
        params=PARAMS,
        controller=LFB,
        initial_state=START,
        t_final=2.0,
        dt=1e-3,
        control_period=0.01,
    )
    args.update(kw)
    return simulate(**args)


@pytest.mark.parametrize("engine", ["numpy", "c"])
def test_an_ideal_sensor_changes_nothing(engine):
    """On either engine (the C engine's sampled loop with the hardware against its batch
    kernel: the same inline law and plant, bit for bit)."""
    plain = _run(engine=engine)
    ideal = _run(sensor=SensorModel(), engine=engine)
    np.testing.assert_array_equal(ideal.state, plain.state)
    np.testing.assert_array_equal(ideal.torque, plain.torque)
    assert ideal.meta["engine"] == engine and ideal.meta["sensor"]["delay_periods"] == 0


@pytest.mark.parametrize("controller", [LFB, LQR], ids=["lfb", "lqr"])
def test_rk4_and_the_reference_see_the_same_noise_and_delay(controller):
    sensor = SensorModel(noise_std=NOISE, delay_periods=2, seed=5)
    rk4 = _run(controller=controller, sensor=sensor)
    ref = _run(controller=controller, sensor=sensor, method="reference")
    assert rk4.status == ref.status == SimStatus.COMPLETED
    assert np.max(np.abs(rk4.state - ref.state)) < RK4_VS_REFERENCE


def test_the_delayed_torque_is_the_torque_computed_periods_earlier():
    """With zero noise, the torque applied after a delay of d periods is the law evaluated at
    the true state d periods earlier; before that the motors apply 0 N m."""
    d = 3
    traj = _run(sensor=SensorModel(delay_periods=d))
    per = 10  # samples per control period (10 ms at dt = 1 ms)
    assert np.all(traj.torque[: d * per] == 0.0)
    instants = np.arange(d, 20) * per
    law = LFB(traj.state[instants - d * per]).torque
    np.testing.assert_allclose(traj.torque[instants], law, rtol=SAME_FORMULA, atol=SAME_FORMULA)


def test_noise_has_the_requested_statistics_and_reproduces():
    sensor = SensorModel(noise_std=NOISE, seed=11)
    noise = sensor.noise(3, 20000)
    np.testing.assert_allclose(noise.std(axis=(0, 1)), NOISE, rtol=0.02)
    np.testing.assert_array_equal(noise, sensor.noise(3, 20000))
    # member i's noise does not depend on the size of the batch
    np.testing.assert_array_equal(sensor.noise(5, 100)[:3], sensor.noise(3, 100))


def test_a_batch_member_equals_its_run_alone():
    sensor = SensorModel(noise_std=NOISE, delay_periods=1, seed=4)
    batch = _run(initial_state=[START, [0.0, 0.0, math.radians(-5.0), 0.0]], sensor=sensor)
    alone = _run(sensor=sensor)
    np.testing.assert_allclose(batch[0].state, alone.state, rtol=0, atol=SAME_FORMULA)


def test_delay_destabilises_the_lqr_before_the_lfb():
    """Physics, not a number: 40 ms of delay at 100 Hz makes the aggressive LQR fall while the
    slower LFB design still recovers from 10 degrees."""
    sensor = SensorModel(delay_periods=4)
    assert _run(controller=LQR, sensor=sensor, t_final=8.0).status == SimStatus.FELL
    lfb = _run(controller=LFB, sensor=sensor, t_final=8.0)
    assert lfb.status == SimStatus.COMPLETED and abs(math.degrees(lfb.theta[-1])) < 2.0


@pytest.mark.parametrize(
    ("make", "message"),
    [
        (lambda: SensorModel(noise_std=(0.0, -1.0, 0.0, 0.0)), "noise_std must be 4 finite"),
        (lambda: SensorModel(noise_std=(0.0, 1.0)), "noise_std must be 4 finite"),
        (
            lambda: SensorModel(delay_periods=-1),
            r"delay_periods must be an integer in \[0, 10000\]",
        ),
        (
            lambda: SensorModel(delay_periods=1.5),
            r"delay_periods must be an integer in \[0, 10000\]",
        ),
        (lambda: _run(control_period=None, sensor=SensorModel()), "sensor needs a sampled"),
    ],
)
def test_bad_sensor_settings_are_named(make, message):
    with pytest.raises(ValueError, match=message):
        make()


def test_delay_line_is_a_fifo_primed_with_idle():
    line = DelayLine(2, "idle")
    assert [line.push(k) for k in range(4)] == ["idle", "idle", 0, 1]
    assert DelayLine(0, "idle").push(7) == 7
