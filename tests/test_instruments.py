"""Gyro, accelerometer and encoders (twr.hardware.instruments) against hand formulas."""

import math

import numpy as np
import pytest

from tolerances import FINITE_DIFFERENCE, SAME_FORMULA
from twr.hardware.instruments import Accelerometer, Encoder, Gyro, Instruments

R, G, PERIOD = 0.045, 9.81, 0.005


def _read(instruments, state, xddot=0.0, thetaddot=0.0, n_samples=1):
    state = np.atleast_2d(np.asarray(state, dtype=float))
    run = instruments.start(len(state), n_samples, PERIOD, R, G)
    n = len(state)
    return run.read(state, np.full(n, xddot), np.full(n, thetaddot))


def test_exact_instruments_read_the_motion():
    state = [0.09, 0.3, math.radians(7.0), -0.4]
    r = _read(Instruments(), state)
    assert r.gyro[0] == -0.4
    assert r.wheel_angle[0] == pytest.approx(0.09 / R - math.radians(7.0), rel=SAME_FORMULA)
    # still and tilted: the specific force is gravity, the naive tilt is the pitch
    tilt = math.atan2(-r.accel_forward[0], r.accel_up[0])
    assert tilt == pytest.approx(math.radians(7.0), rel=SAME_FORMULA)


def test_the_accelerometer_reads_specific_force_at_its_mounting_point():
    """Along a smooth motion x(t), theta(t), the reading equals the second difference of the
    mounting point's position minus gravity, on the body's axes."""
    h = 0.12
    acc = Instruments(accelerometer=Accelerometer(height=h))

    def x(t):
        return 0.3 * math.sin(2.0 * t)

    def th(t):
        return 0.4 * math.cos(3.0 * t)

    def point(t):
        return np.array([x(t) + h * math.sin(th(t)), h * math.cos(th(t))])

    t0, step = 0.7, 1e-4
    accel = (point(t0 + step) - 2 * point(t0) + point(t0 - step)) / step**2
    specific = accel + np.array([0.0, G])
    c, s = math.cos(th(t0)), math.sin(th(t0))
    forward, up = specific @ np.array([c, -s]), specific @ np.array([s, c])
    xddot = -1.2 * math.sin(2.0 * t0)
    thetadot, thetaddot = -1.2 * math.sin(3.0 * t0), -3.6 * math.cos(3.0 * t0)
    r = _read(acc, [x(t0), 0.6 * math.cos(2.0 * t0), th(t0), thetadot], xddot, thetaddot)
    assert r.accel_forward[0] == pytest.approx(forward, abs=FINITE_DIFFERENCE * 10)
    assert r.accel_up[0] == pytest.approx(up, abs=FINITE_DIFFERENCE * 10)


def test_the_naive_tilt_is_blind_to_a_lean_held_by_acceleration():
    """Body still at 10 degrees because the wheels accelerate at g tan(theta): the specific
    force points along the body, so the accelerometer's tilt reads upright."""
    theta = math.radians(10.0)
    r = _read(Instruments(), [0.0, 0.0, theta, 0.0], xddot=G * math.tan(theta))
    assert abs(math.atan2(-r.accel_forward[0], r.accel_up[0])) < SAME_FORMULA


def test_the_encoder_counts_whole_counts():
    inst = Instruments(encoder=Encoder(counts_per_rev=1920))
    step = 2 * math.pi / 1920
    assert inst.encoder.resolution == pytest.approx(step, rel=SAME_FORMULA)
    angles = np.array([0.0, 0.4 * step, 1.0 * step + 1e-12, -0.2 * step, 10.7 * step])
    state = np.zeros((len(angles), 4))
    state[:, 0] = angles * R
    read = _read(inst, state).wheel_angle / step
    np.testing.assert_allclose(read, [0.0, 0.0, 1.0, -1.0, 10.0], atol=1e-9)


def test_gyro_bias_walk_has_the_variance_of_a_random_walk():
    """After j periods the walk has variance bias_walk^2 j period; 4000 members, checked at
    5 standard errors of a variance estimate (sqrt(2/n))."""
    walk, n, samples = 0.02, 4000, 201
    inst = Instruments(gyro=Gyro(bias=0.01, bias_walk=walk), seed=3)
    run = inst.start(n, samples, PERIOD, R, G)
    assert np.all(run.bias[:, 0] == 0.01)
    var = np.var(run.bias[:, -1] - 0.01)
    expected = walk**2 * (samples - 1) * PERIOD
    assert abs(var / expected - 1) < 5 * math.sqrt(2 / n)


def test_each_member_has_its_own_seeded_noise():
    inst = Instruments(
        gyro=Gyro(noise_std=0.01, bias_std=0.02, bias_walk=0.01),
        accelerometer=Accelerometer(noise_std=0.05),
        seed=11,
    )
    state = np.zeros((3, 4))
    batch = inst.start(3, 10, PERIOD, R, G).read(state, np.zeros(3), np.zeros(3))
    alone = inst.start(1, 10, PERIOD, R, G).read(state[:1], np.zeros(1), np.zeros(1))
    assert batch.gyro[0] == alone.gyro[0] and batch.accel_up[0] == alone.accel_up[0]
    assert len(set(batch.gyro)) == 3
    other = Instruments(gyro=inst.gyro, accelerometer=inst.accelerometer, seed=12)
    again = other.start(1, 10, PERIOD, R, G).read(state[:1], np.zeros(1), np.zeros(1))
    assert again.gyro[0] != alone.gyro[0]


@pytest.mark.parametrize(
    "make, words",
    [
        (lambda: Gyro(noise_std=-1.0), "noise_std (gyro white noise per sample, rad/s) must be"),
        (lambda: Gyro(bias=math.inf), "bias (gyro initial bias, rad/s) must be"),
        (lambda: Accelerometer(height="0.1"), "height (accelerometer height above the axle, m)"),
        (lambda: Encoder(counts_per_rev=12.5), "counts_per_rev (encoder counts per wheel"),
        (lambda: Encoder(counts_per_rev=-1), "counts_per_rev (encoder counts per wheel"),
        (lambda: Instruments(gyro=0.1), "gyro must be a twr.hardware.instruments.Gyro"),
        (lambda: Instruments(seed=1.5), "seed must be an integer"),
    ],
)
def test_bad_instrument_values_are_one_line_errors(make, words):
    with pytest.raises(ValueError) as info:
        make()
    assert str(info.value).startswith(words) and "\n" not in str(info.value)


def test_a_sensors_table_from_a_robot_file(tmp_path):
    from twr.hardware.instruments import INSTRUMENT_PRESETS, load_instruments
    from twr.params import load_params, preset

    path = tmp_path / "robot.toml"
    path.write_text(
        'base = "hobby"\n[sensors]\nbase = "mpu6050"\n'
        "[sensors.accelerometer]\nheight = 0.02\n[sensors.encoder]\ncounts_per_rev = 4096\n"
    )
    assert load_params(path) == preset("hobby")
    got = load_instruments(path)
    imu = INSTRUMENT_PRESETS["mpu6050"]
    assert got.gyro == imu.gyro and got.accelerometer.noise_std == imu.accelerometer.noise_std
    assert got.accelerometer.height == 0.02 and got.encoder.counts_per_rev == 4096
    plain = tmp_path / "plain.toml"
    plain.write_text('base = "hobby"\n[sensors.gyro]\nnoise_std = 0.001\n')
    assert load_instruments(plain) == Instruments(gyro=Gyro(noise_std=0.001))


@pytest.mark.parametrize(
    "table, words",
    [
        ('[sensors]\nbase = "bno055"\n', "[sensors] base must be one of ['mpu6050']"),
        ("[sensors]\nmagnetometer = {}\n", "[sensors] unknown keys ['magnetometer']"),
        ("[sensors.gyro]\nnoise = 1\n", "[sensors.gyro] unknown keys ['noise']"),
        ("[sensors.gyro]\nbias_walk = -1\n", "[sensors.gyro] bias_walk (gyro bias random walk"),
        ("[sensors.encoder]\ncounts_per_rev = 0.5\n", "[sensors.encoder] counts_per_rev"),
    ],
)
def test_bad_sensors_tables_are_one_line_errors(tmp_path, table, words):
    from twr.hardware.instruments import load_instruments

    path = tmp_path / "robot.toml"
    path.write_text('base = "hobby"\n' + table)
    with pytest.raises(ValueError) as info:
        load_instruments(path)
    assert words in str(info.value) and "\n" not in str(info.value)
    assert str(info.value).startswith(f"robot file {path}: ")
