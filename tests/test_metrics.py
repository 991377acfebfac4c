"""Metrics on signals whose values are known in closed form."""

import math

import numpy as np
import pytest

from tolerances import ISE_QUADRATURE, RMS_QUADRATURE, SAME_FORMULA, SETTLING_ON_FINE_GRID
from twr.analysis import metrics

T = np.linspace(0.0, 10.0, 100001)


def approx_grid(expected):
    """A settling time as exact as the grid T allows."""
    return pytest.approx(expected, abs=SETTLING_ON_FINE_GRID)


def test_settling_time_of_an_exponential():
    y = 2.0 * np.exp(-T)  # |y| <= 2 % of 2 from t = ln(50)
    assert metrics.settling_time(T, y, 0.0) == pytest.approx(
        math.log(50.0), abs=SETTLING_ON_FINE_GRID
    )


def test_settling_time_towards_a_reference_from_the_other_side():
    y = 0.5 * (1.0 - np.exp(-2.0 * T))  # to 0.5 from 0: band 0.01
    assert metrics.settling_time(T, y, 0.5) == pytest.approx(
        math.log(50.0) / 2.0, abs=SETTLING_ON_FINE_GRID
    )


def test_zero_initial_error_uses_the_peak_excursion():
    y = T * np.exp(-T)  # starts on its target 0, peaks at 1/e when t = 1
    expected = T[np.nonzero(np.abs(y) > 0.02 / math.e)[0][-1] + 1]
    assert metrics.settling_time(T, y, 0.0) == expected
    assert metrics.settling_time(T, np.zeros_like(T), 0.0) == 0.0


def test_unsettled_signals_give_nan():
    assert math.isnan(metrics.settling_time(T, np.cos(T), 0.0))
    y = np.exp(-T)
    y[-100:] = np.nan  # the member ended early
    assert metrics.settling_time(T, y, 0.0) == pytest.approx(
        math.log(50.0), abs=SETTLING_ON_FINE_GRID
    )


def test_overshoot():
    y = np.exp(-T) * np.cos(2 * T)
    # first minimum past zero, found numerically on the fine grid
    assert metrics.overshoot_pct(y) == pytest.approx(-np.min(y) * 100, rel=SAME_FORMULA)
    assert metrics.overshoot_pct(-y) == pytest.approx(-np.min(y) * 100, rel=SAME_FORMULA)
    assert metrics.overshoot_pct(np.exp(-T)) == 0.0


def test_integrals_and_rms():
    assert metrics.ise(T, np.exp(-T)) == pytest.approx((1 - math.exp(-20)) / 2, rel=ISE_QUADRATURE)
    assert metrics.torque_energy(T, 3.0 * np.ones_like(T)) == pytest.approx(90.0, rel=SAME_FORMULA)
    assert metrics.rms_error(T, np.sin(2 * math.pi * T) + 1.0, 1.0) == pytest.approx(
        1 / math.sqrt(2), rel=RMS_QUADRATURE
    )
    assert metrics.peak_abs(np.array([1.0, -4.0, np.nan, 2.0])) == 4.0
