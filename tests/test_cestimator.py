"""The complementary filter in C (``twr_complementary.h`` of ``twr export-c --estimator
complementary``) gives the Python filter's estimates on the same readings."""

from __future__ import annotations

import subprocess
from dataclasses import replace

import numpy as np
import pytest

from tolerances import ESTIMATOR_C_VS_PYTHON, ESTIMATOR_FLOAT
from tools import require_tool
from twr.cli import main
from twr.firmware.complementary import complementary_header, estimator_files
from twr.firmware.kalman import kalman_export
from twr.hardware.estimators import ComplementaryFilter
from twr.hardware.instruments import INSTRUMENT_PRESETS, Readings
from twr.params import preset

PERIOD, HEIGHT = 0.005, 0.02
STRICT = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-Wdouble-promotion", "-O2"]

HARNESS = r"""#include <stdio.h>
#include "twr_complementary.h"
/* Reads gyro, forward and up specific force, wheel angle per line; prints the estimate. */
int main(void) {
    twr_complementary f;
    double v[4];
    twr_real s[4];
    twr_complementary_init(&f);
    while (scanf("%lf %lf %lf %lf", &v[0], &v[1], &v[2], &v[3]) == 4) {
        twr_complementary_update(&f, (twr_real)v[0], (twr_real)v[1], (twr_real)v[2],
                                 (twr_real)v[3], s);
        printf("%.17g %.17g %.17g %.17g\n", (double)s[0], (double)s[1], (double)s[2],
               (double)s[3]);
    }
    return 0;
}
"""


def _readings(n: int = 2000) -> np.ndarray:
    """A robot swaying and rolling, read by a biased, noisy IMU and a counting encoder."""
    rng = np.random.default_rng(7)
    t = np.arange(n) * PERIOD
    theta = 0.1 * np.sin(3 * t) + 0.05 * np.sin(11 * t)
    rate = 0.3 * np.cos(3 * t) + 0.55 * np.cos(11 * t)
    xddot = 0.4 * np.sin(2 * t)
    g = 9.81
    forward = xddot * np.cos(theta) - g * np.sin(theta) + 0.05 * rng.standard_normal(n)
    up = xddot * np.sin(theta) + g * np.cos(theta) + 0.05 * rng.standard_normal(n)
    wheel = np.round((0.1 * t - 0.2 * np.cos(2 * t) / 0.045 - theta) / 0.003) * 0.003
    gyro = rate + 0.01 + 0.002 * rng.standard_normal(n)
    return np.stack([gyro, forward, up, wheel], axis=1)


def _python(readings: np.ndarray) -> np.ndarray:
    params = preset("hobby")
    instruments = INSTRUMENT_PRESETS["mpu6050"]
    instruments = replace(
        instruments, accelerometer=replace(instruments.accelerometer, height=HEIGHT)
    )
    run = ComplementaryFilter().start(params, PERIOD, instruments, 1)
    rows = [run.update(Readings(*(np.array([v]) for v in r)), np.zeros(1))[0] for r in readings]
    return np.array(rows)


def run_harness(folder, exe, flags, rows: np.ndarray) -> np.ndarray:
    """Build the folder's harness.c (strict flags, ``flags``) as ``exe``, feed it ``rows`` one
    line each and return the estimates it prints."""
    cc = require_tool("cc", "apt-get install gcc")
    build = [cc, *STRICT, *flags, "-I", str(folder), str(folder / "harness.c"), "-lm"]
    subprocess.run([*build, "-o", str(exe)], check=True)
    text = "\n".join(" ".join(f"{v:.17g}" for v in row) for row in rows) + "\n"
    done = subprocess.run([str(exe)], input=text, capture_output=True, text=True, check=True)
    return np.array([[float(v) for v in line.split()] for line in done.stdout.splitlines()])


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    out = tmp_path_factory.mktemp("cf") / "export"
    argv = ["export-c", "--controller", "lqr", "--preset", "hobby", "--control-period"]
    argv += [str(PERIOD), "--estimator", "complementary", "--accel-height", str(HEIGHT)]
    assert main([*argv, "--out", str(out)]) == 0
    (out / "harness.c").write_text(HARNESS)
    return out


@pytest.mark.parametrize(
    ("precision", "flags", "tolerance"),
    [("double", [], ESTIMATOR_C_VS_PYTHON), ("float", ["-DTWR_USE_FLOAT"], ESTIMATOR_FLOAT)],
)
def test_the_c_filter_gives_the_python_estimates(folder, tmp_path, precision, flags, tolerance):
    readings = _readings()
    c_estimates = run_harness(folder, tmp_path / f"harness_{precision}", flags, readings)
    expected = _python(readings)
    assert c_estimates.shape == expected.shape
    error = np.max(np.abs(c_estimates - expected), axis=0)
    assert np.all(error < tolerance), error
    # the filter does something: its pitch is not the naive accelerometer tilt
    naive = np.arctan2(-readings[:, 1], readings[:, 2])
    assert np.max(np.abs(expected[:, 2] - naive)) > 100 * tolerance


def test_the_estimator_needs_the_control_period(tmp_path, capsys):
    argv = ["export-c", "--controller", "lqr", "--estimator", "complementary"]
    assert main([*argv, "--out", str(tmp_path / "x")]) == 2
    assert "--control-period" in capsys.readouterr().err


def test_estimator_files_write_the_header_of_either_filter():
    hobby, imu = preset("hobby"), INSTRUMENT_PRESETS["mpu6050"]
    comp = estimator_files("complementary", hobby, 0.005, "cmd", accel_height=0.03)
    assert comp == {
        "twr_complementary.h": complementary_header(
            ComplementaryFilter(), hobby.r, 0.005, 0.03, "cmd"
        )
    }
    kal = estimator_files("kalman", hobby, 0.005, "cmd", instruments=imu, sensors="mpu6050")
    assert kal == {"twr_kalman.h": kalman_export(hobby, 0.005, imu, None, "cmd", "mpu6050")}
    with pytest.raises(ValueError, match="estimator must be one of"):
        estimator_files("luenberger", hobby, 0.005, "cmd")
