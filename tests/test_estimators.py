"""Complementary and Kalman filters (twr.hardware.estimators): the gain against python-control, and
the closed loop sensor -> estimator -> controller on the hobby robot."""

import math
from dataclasses import replace

import control
import numpy as np
import pytest

from tolerances import KALMAN_FLOOR_DEG, RICCATI_RESIDUAL
from twr import LFBController, SimStatus, preset, simulate
from twr.design import design_lfb
from twr.hardware.estimators import ComplementaryFilter, KalmanFilter, kalman_design
from twr.hardware.instruments import INSTRUMENT_PRESETS, Instruments
from twr.hardware.motor import PRESET_MOTORS
from twr.hardware.sensing import SensorModel
from twr.sim.loop import LoopSpec

HOBBY = preset("hobby")
MOTOR = PRESET_MOTORS["hobby"]
PERIOD = 0.005
LFB = LFBController(HOBBY, design_lfb(HOBBY, math.radians(60.0)))
#: An MPU-6050-class IMU 0.1 m above the axle and the 37D motor's 1920-count encoders.
IMU = replace(INSTRUMENT_PRESETS["mpu6050"], seed=1)
STARTS = [[0.0, 0.0, math.radians(p), 0.0] for p in (2.0, 5.0, 10.0, 20.0)]


@pytest.mark.parametrize("plant", ["paper", "reaction"])
def test_the_kalman_gain_is_python_controls_dlqe(plant):
    """dlqe gives the predictor gain L = A P C' (C P C' + R)^-1 with the prior covariance P;
    the filter's gain K = P C' (C P C' + R)^-1 is its measurement update, so L = A K."""
    d = kalman_design(HOBBY, PERIOD, IMU, torque_std=0.1, plant=plant)
    L, P, _ = control.dlqe(d["A"], d["G"], d["C"], d["Q"], d["R"])
    scale = np.max(np.abs(P))
    np.testing.assert_allclose(d["P"], P, rtol=0, atol=RICCATI_RESIDUAL * scale)
    np.testing.assert_allclose(d["A"] @ d["K"], L, rtol=1e-6, atol=1e-9 * np.max(np.abs(L)))
    poles = np.linalg.eigvals(d["A"] - L @ d["C"])
    assert np.all(np.abs(poles) < 1.0)


def test_the_kalman_model_is_the_linearised_robot_held_over_a_period():
    """A(period) = expm(A period) of the 5-state model: the bias is constant, a torque held
    over one period moves the state by B(period)."""
    d = kalman_design(HOBBY, PERIOD, IMU, torque_std=0.1)
    assert d["A"][4, 4] == 1.0 and np.all(d["A"][4, :4] == 0) and d["B"][4, 0] == 0
    # the encoder row reads x / r - theta, the gyro row thetadot + bias
    np.testing.assert_array_equal(d["C"][0], [0, 0, 0, 1, 1])
    np.testing.assert_allclose(d["C"][2], [1 / HOBBY.r, 0, -1, 0, 0])
    # the accelerometer row: xddot + h thetaddot - g theta of the linearised model
    from twr.plants.model import linearise

    a, b = linearise(HOBBY)
    np.testing.assert_allclose(d["C"][1, :4], a[1] + 0.1 * a[3] - [0, 0, HOBBY.g, 0])
    np.testing.assert_allclose(d["D"][1, 0], b[1, 0] + 0.1 * b[3, 0])


LOOP = dict(
    params=HOBBY, controller=LFB, control_period=PERIOD, instruments=IMU, estimator=KalmanFilter()
)


def _balance(estimator, motor=None, instruments=IMU, starts=STARTS, **kw):
    run = {**LOOP, "instruments": instruments, "estimator": estimator}
    return simulate(**run, initial_state=starts, t_final=10.0, motor=motor, **kw)


def _upright(traj, within_deg):
    """Every member completed, its pitch in the last 2.5 s within ``within_deg``."""
    last = np.abs(np.degrees(traj.state[:, -2500:, 2]))
    return bool(np.all(traj.status == SimStatus.COMPLETED) and np.max(last) < within_deg)


#: Seeds of the instruments' noise over which the Kalman filter's noise floor is measured.
FLOOR_SEEDS = range(1, 33)


@pytest.mark.parametrize("motor", [None, MOTOR], ids=["ideal-torque", "motors"])
def test_the_kalman_filter_balances_the_hobby_robot(motor, request):
    """IMU and encoders -> Kalman filter -> LFB at 200 Hz, from 2 to 20 degrees, with and
    without the 12 V motors: every member of 32 noise seeds x 4 starts stays up, and its pitch
    in the last 2.5 s (the noise floor) is a few hundredths of a degree. One member's floor
    moves with the last digits of the Kalman gain (which encoder count is read), so the floor
    is checked as a distribution: median, 90th percentile and largest (tolerances.py)."""
    bound = KALMAN_FLOOR_DEG[request.node.callspec.id]
    floors = []
    for seed in FLOOR_SEEDS:
        traj = _balance(KalmanFilter(), motor, instruments=replace(IMU, seed=seed))
        assert np.all(traj.status == SimStatus.COMPLETED), f"seed {seed}: {traj.message}"
        floors += np.max(np.abs(np.degrees(traj.state[:, -2500:, 2])), axis=1).tolist()
    assert len(floors) == len(FLOOR_SEEDS) * len(STARTS)
    assert np.median(floors) < bound["median"]
    assert np.percentile(floors, 90) < bound["p90"]
    assert max(floors) < bound["max"]
    assert traj.meta["estimator"] == {"kind": "KalmanFilter", "torque_std": 0.1}
    assert traj.meta["instruments"]["encoder"]["counts_per_rev"] == 1920


def test_the_complementary_filter_balances_the_hobby_robot():
    """Without the motors from 2 to 20 degrees; with them from 2 and 5 degrees when the
    accelerometer is 0.1 m above the axle (from 10 degrees it falls), from all four when it
    sits on the axle (docs/hardware.md). It wobbles by up to a degree (measured 0.14-1.07 in
    the last 2.5 s), ten to twenty times the Kalman filter's."""
    assert _upright(_balance(ComplementaryFilter()), 1.5)
    assert _upright(_balance(ComplementaryFilter(), MOTOR, starts=STARTS[:2]), 1.5)
    at_axle = replace(IMU, accelerometer=replace(IMU.accelerometer, height=0.0))
    assert _upright(_balance(ComplementaryFilter(), MOTOR, instruments=at_axle), 1.5)


def test_the_kalman_filter_knows_the_motor():
    """With motors the filter's input is the driver's voltage and its model has the back-EMF;
    on exact instruments (its gain then trusts the accelerometer fully) it balances from 2 to
    20 degrees through the motors."""
    assert _upright(_balance(KalmanFilter(), MOTOR, instruments=Instruments()), 0.01)
    d = kalman_design(HOBBY, PERIOD, IMU, 0.1, MOTOR)
    L, _, _ = control.dlqe(d["A"], d["G"], d["C"], d["Q"], d["R"])
    np.testing.assert_allclose(d["A"] @ d["K"], L, rtol=1e-6, atol=1e-9 * np.max(np.abs(L)))
    # one volt held over a period, from rest: the torque it gives, through B(period)
    plain = kalman_design(HOBBY, PERIOD, IMU, 0.1)
    per_volt = MOTOR.wheel_torque_per_amp / MOTOR.resistance
    np.testing.assert_allclose(d["B"][:, 0], per_volt * plain["B"][:, 0], rtol=0.05)


def test_the_uncompensated_complementary_filter_lets_the_robot_fall():
    """Its accelerometer tilt reads upright while the wheels hold a lean by accelerating, so
    the estimate follows the wrong tilt and the robot falls, even from 2 degrees without
    noise."""
    traj = _balance(ComplementaryFilter(compensate=False), instruments=Instruments())
    assert np.all(traj.status == SimStatus.FELL)


def test_a_delay_applies_to_the_estimated_loop():
    plain = _balance(KalmanFilter(), starts=STARTS[1])
    delayed = _balance(KalmanFilter(), starts=STARTS[1], sensor=SensorModel(delay_periods=1))
    assert np.all(delayed.torque[:5] == 0.0) and plain.torque[0] != 0.0
    assert delayed.status == SimStatus.COMPLETED


@pytest.mark.parametrize(
    "change, words",
    [
        (dict(estimator=None), "instruments and estimator go together"),
        (dict(instruments=None), "instruments and estimator go together"),
        (dict(control_period=None), "instruments need a sampled controller"),
        (dict(sensor=SensorModel(noise_std=(0, 0.1, 0, 0))), "sensor noise_std adds noise"),
        (dict(estimator="kalman"), "estimator must be a twr.hardware.estimators.Estimator"),
        (
            dict(instruments={"gyro": 1}),
            "instruments must be a twr.hardware.instruments.Instruments",
        ),
    ],
)
def test_bad_feedback_paths_are_refused(change, words):
    with pytest.raises(ValueError, match=words):
        LoopSpec(**{**LOOP, "t_final": 1.0, **change})


def test_other_engines_refuse_the_estimator():
    run = {**LOOP, "initial_state": STARTS[0], "t_final": 0.1}

    class OwnFilter(KalmanFilter):
        pass

    with pytest.raises(ValueError, match="engine='c' implements the estimators .* got OwnFilter"):
        simulate(**{**run, "estimator": OwnFilter()}, engine="c")
    assert simulate(**{**run, "estimator": OwnFilter()}).meta["engine"] == "numpy"
    with pytest.raises(ValueError, match="estimator run with method='rk4' only"):
        simulate(**run, method="reference")


@pytest.mark.parametrize(
    "make, words",
    [
        (lambda: KalmanFilter(torque_std=0.0), "torque_std must be a finite number > 0 N m"),
        (
            lambda: ComplementaryFilter(time_constant=-1),
            "time_constant must be a finite number > 0",
        ),
        (lambda: ComplementaryFilter(bias_gain=math.nan), "bias_gain must be a finite number >= 0"),
        (lambda: ComplementaryFilter(compensate=1), "compensate must be True or False"),
    ],
)
def test_bad_estimator_settings_are_one_line_errors(make, words):
    with pytest.raises(ValueError, match=words):
        make()
