"""The largest tilt recovered through the motors and its current (twr.analysis.motor_limits)."""

import math

import pytest

from tolerances import SAME_FORMULA
from twr import LFBController, preset
from twr.analysis.motor_limits import largest_recoverable_tilt, winding_current
from twr.design import design_lfb
from twr.hardware.motor import PRESET_MOTORS

HOBBY = preset("hobby")
MOTOR = PRESET_MOTORS["hobby"]
LFB30 = LFBController(HOBBY, design_lfb(HOBBY, math.radians(30.0)))


def test_the_winding_current_of_a_torque():
    per_amp = 2 * MOTOR.gear_efficiency * MOTOR.gear_ratio * MOTOR.torque_constant
    assert winding_current(1.0, MOTOR) == pytest.approx(1.0 / per_amp, rel=SAME_FORMULA)
    assert winding_current(MOTOR.stall_torque, MOTOR) == pytest.approx(5.5, rel=SAME_FORMULA)


def _limit(motor, **kw):
    args = dict(params=HOBBY, controller=LFB30, motor=motor, t_final=6.0, step_deg=4.0)
    return largest_recoverable_tilt(**{**args, "max_deg": 40.0, **kw})


def test_a_weaker_battery_recovers_less_and_the_current_stays_in_the_limit():
    """Measured (step 4 degrees, 6 s): the 30 degree design recovers from 28 degrees with
    ideal torque and through the motors at 12 V, less at 7.4 V (a 2S battery); the current
    never exceeds the driver's limit."""
    ideal, full, low = _limit(None), _limit(MOTOR), _limit(MOTOR.replace(supply_voltage=7.4))
    assert ideal.tilt_deg >= full.tilt_deg >= low.tilt_deg > 0
    assert full.tilt_deg >= 20.0
    for result in (full, low):
        assert 0 < result.worst_current_A <= MOTOR.current_limit * (1 + SAME_FORMULA)
    assert math.isnan(ideal.worst_current_A) and ideal.worst_torque_Nm > MOTOR.stall_torque


def test_the_grid_is_validated():
    with pytest.raises(ValueError, match="0 < step_deg <= max_deg < 90"):
        _limit(MOTOR, max_deg=95.0)


def test_the_saturated_fraction_counts_every_step_or_is_not_given():
    """The fraction of steps at the supply or current limit needs a record of every step;
    from a coarser record it is NaN, not a fraction of the samples."""
    every = _limit(MOTOR.replace(supply_voltage=7.4))
    coarse = _limit(MOTOR.replace(supply_voltage=7.4), record_every=10)
    assert 0 < every.saturated_fraction < 1
    assert math.isnan(coarse.saturated_fraction)
    assert coarse.tilt_deg == every.tilt_deg and coarse.worst_torque_Nm == every.worst_torque_Nm
