"""The Kalman filter in C for the firmware (``twr_kalman.h`` of ``twr export-c --estimator
kalman``: libtwr's own twr_kalman_update with the Python design) gives the Python filter's
estimates on the same readings and inputs, in double and in float."""

from __future__ import annotations

import numpy as np
import pytest

from test_cestimator import PERIOD, _readings, run_harness
from tolerances import KALMAN_C_VS_PYTHON, KALMAN_FLOAT
from tools import run_cli
from twr.cli import main
from twr.hardware.estimators import KalmanFilter
from twr.hardware.instruments import INSTRUMENT_PRESETS, Readings
from twr.hardware.motor import PRESET_MOTORS
from twr.params import preset

HARNESS = r"""#include <stdio.h>
#include "twr_kalman.h"
/* Reads gyro, forward and up specific force, wheel angle and the input per line; prints the
 * estimate. */
int main(void) {
    twr_estimator_state f;
    twr_readings r;
    double v[5];
    twr_real s[4];
    twr_estimator_reset(&f);
    while (scanf("%lf %lf %lf %lf %lf", &v[0], &v[1], &v[2], &v[3], &v[4]) == 5) {
        r.gyro = (twr_real)v[0];
        r.accel_forward = (twr_real)v[1];
        r.accel_up = (twr_real)v[2];
        r.wheel_angle = (twr_real)v[3];
        twr_kalman_update(twr_kalman_design(), &f, &r, (twr_real)v[4], s);
        printf("%.17g %.17g %.17g %.17g\n", (double)s[0], (double)s[1], (double)s[2],
               (double)s[3]);
    }
    return 0;
}
"""


def _inputs(n: int) -> np.ndarray:
    """The input of each period: a voltage swinging within the supply."""
    return 6.0 * np.sin(np.arange(n) * PERIOD * 5.0)


def _python(readings: np.ndarray, inputs: np.ndarray, plant: str = "paper") -> np.ndarray:
    run = KalmanFilter().start(
        preset("hobby"), PERIOD, INSTRUMENT_PRESETS["mpu6050"], 1, PRESET_MOTORS["hobby"], plant
    )
    rows = [
        run.update(Readings(*(np.array([v]) for v in r)), np.array([u]))[0]
        for r, u in zip(readings, inputs, strict=True)
    ]
    return np.array(rows)


def _export(out, *extra: str):
    argv = ["export-c", "--controller", "lqr", "--preset", "hobby", "--control-period"]
    argv += [str(PERIOD), "--motor", "--estimator", "kalman", "--sensors", "mpu6050", *extra]
    assert main([*argv, "--out", str(out)]) == 0
    (out / "harness.c").write_text(HARNESS)
    return out


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    return _export(tmp_path_factory.mktemp("kf") / "export")


def test_the_filter_of_a_reaction_plant_export_has_that_plants_model(tmp_path):
    out = _export(tmp_path / "export", "--plant", "reaction")
    assert "plant reaction" in (out / "twr_kalman.h").read_text()
    readings = _readings()
    inputs = _inputs(len(readings))
    c_estimates = run_harness(out, tmp_path / "harness", [], np.column_stack([readings, inputs]))
    expected = _python(readings, inputs, "reaction")
    assert np.max(np.abs(c_estimates - expected)) < KALMAN_C_VS_PYTHON
    assert np.max(np.abs(_python(readings, inputs) - expected)) > 100 * KALMAN_C_VS_PYTHON


@pytest.mark.parametrize(
    ("precision", "flags", "tolerance"),
    [("double", [], KALMAN_C_VS_PYTHON), ("float", ["-DTWR_USE_FLOAT"], KALMAN_FLOAT)],
)
def test_the_c_filter_gives_the_python_estimates(folder, tmp_path, precision, flags, tolerance):
    readings = _readings()
    inputs = _inputs(len(readings))
    rows = np.column_stack([readings, inputs])
    c_estimates = run_harness(folder, tmp_path / f"harness_{precision}", flags, rows)
    expected = _python(readings, inputs)
    assert c_estimates.shape == expected.shape
    error = np.max(np.abs(c_estimates - expected), axis=0)
    assert np.all(error < tolerance), error
    # the input matters: the estimate with another input differs
    other = _python(readings, np.zeros(len(readings)))
    assert np.max(np.abs(other - expected)) > 100 * tolerance


@pytest.mark.parametrize(
    "extra, words",
    [
        ((), "--estimator kalman needs --sensors"),
        (("--sensors", "mpu6050", "--accel-height", "0.1"), "not --accel-height"),
    ],
)
def test_bad_kalman_exports_exit_2_in_one_line(capsys, tmp_path, extra, words):
    argv = ["export-c", "--controller", "lqr", "--control-period", "0.005"]
    code, _, err = run_cli(capsys, *argv, "--estimator", "kalman", *extra, "--out", str(tmp_path))
    assert code == 2 and words in err and len(err.strip().splitlines()) == 1


def test_sensors_go_with_the_kalman_export(capsys, tmp_path):
    argv = ["export-c", "--controller", "lqr", "--control-period", "0.005", "--sensors", "mpu6050"]
    code, _, err = run_cli(capsys, *argv, "--out", str(tmp_path))
    assert code == 2 and "--sensors is for --estimator kalman" in err
