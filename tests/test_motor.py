"""DC gear motors and their driver (twr.hardware.motor): hand formulas, the [motor] table, the
loop."""

import math

import numpy as np
import pytest

from tolerances import EQUIVALENT_FORMULATIONS, INDUCTANCE_STEP_HOLD, SAME_FORMULA
from twr import LFBController, SimStatus, preset, simulate
from twr.design import design_lfb
from twr.hardware.motor import (
    MOTOR_PRESETS,
    MotorModel,
    from_datasheet,
    load_motor,
    motor_from_table,
)
from twr.params import load_params
from twr.sim.loop import LoopSpec

# Round numbers so that the hand formulas are plain arithmetic.
MOTOR = MotorModel(
    torque_constant=0.02,
    back_emf_constant=0.02,
    resistance=2.0,
    gear_ratio=30.0,
    gear_efficiency=0.8,
    current_limit=10.0,
    supply_voltage=12.0,
)
PER_AMP = 2 * 0.8 * 30.0 * 0.02  # both motors, at the wheel: 0.96 N m/A
PARAMS = preset("paper")
LFB = LFBController(PARAMS, design_lfb(PARAMS, math.radians(60.0)))
START = [0.0, 0.0, math.radians(10.0), 0.0]


def test_stall_torque_is_the_voltage_over_the_resistance():
    stall = PER_AMP * 12.0 / 2.0  # 6 A < 10 A: voltage-limited
    assert MOTOR.stall_torque == pytest.approx(stall, rel=SAME_FORMULA)
    torque, limited = MOTOR.torque(12.0, 0.0)
    assert torque == pytest.approx(stall, rel=SAME_FORMULA) and not limited


def test_no_load_speed_gives_zero_torque():
    w0 = 12.0 / (0.02 * 30.0)  # 20 rad/s at the wheel
    assert MOTOR.no_load_speed == pytest.approx(w0, rel=SAME_FORMULA)
    torque, _ = MOTOR.torque(12.0, w0)
    assert abs(torque) < SAME_FORMULA


def test_the_current_limit_caps_the_stall_torque():
    motor = MOTOR.replace(current_limit=3.0)
    assert motor.stall_torque == pytest.approx(PER_AMP * 3.0, rel=SAME_FORMULA)
    torque, limited = motor.torque(12.0, 0.0)
    assert torque == pytest.approx(PER_AMP * 3.0, rel=SAME_FORMULA) and limited
    torque, limited = motor.torque(-12.0, 0.0)
    assert torque == pytest.approx(-PER_AMP * 3.0, rel=SAME_FORMULA) and limited


@pytest.mark.parametrize("speed", [-10.0, 0.0, 5.0, 10.0, 15.0, 25.0])
def test_back_emf_makes_the_torque_fall_linearly_with_speed(speed):
    """T(w) = 2 eta N Kt (V - Ke N w) / R: the line from the stall torque to 0 at w0 (and a
    braking torque beyond it)."""
    stall, w0 = PER_AMP * 6.0, 20.0
    hand = min(stall * (1.0 - speed / w0), PER_AMP * 10.0)
    torque, _ = MOTOR.torque(12.0, speed)
    assert torque == pytest.approx(hand, rel=SAME_FORMULA, abs=SAME_FORMULA)


def test_the_driver_delivers_a_request_it_can_reach():
    speeds = np.array([-10.0, 0.0, 3.0, 12.0])
    request = np.array([2.0, -4.0, 1.0, 0.5])
    volts, at_supply = MOTOR.voltage(request, speeds)
    assert not np.any(at_supply)
    torque, limited = MOTOR.torque(volts, speeds)
    np.testing.assert_allclose(torque, request, rtol=SAME_FORMULA)
    assert not np.any(limited)
    # beyond the supply: the voltage is clipped and the torque is what 12 V gives
    volts, at_supply = MOTOR.voltage(5.0, 15.0)
    assert at_supply and volts == 12.0


def test_the_inductance_is_a_first_order_lag_of_the_current():
    motor = MOTOR.replace(inductance=2e-3)  # L / R = 1 ms
    current = motor.current_after(0.0, 12.0, 0.0, 1e-3)
    assert current == pytest.approx(6.0 * (1.0 - math.exp(-1.0)), rel=SAME_FORMULA)
    assert MOTOR.current_after(0.0, 12.0, 0.0, 1e-3) == 6.0


def test_the_datasheet_motor_reproduces_its_datasheet():
    """Pololu 37D 30:1 at 12 V: stall 14 kgf cm at 5.5 A, 0.2 A at the no-load speed 330 rpm."""
    motor = MOTOR_PRESETS["pololu_37d_30"]
    assert motor.stall_torque / 2 == pytest.approx(14.0 * 0.0980665, rel=SAME_FORMULA)
    w_nl = 330.0 * 2 * math.pi / 60
    assert motor.steady_current(12.0, w_nl) == pytest.approx(0.2, rel=SAME_FORMULA)
    again = from_datasheet(
        voltage=12.0,
        no_load_rpm=330.0,
        no_load_current=0.2,
        stall_torque=14.0 * 0.0980665,
        stall_current=5.5,
        gear_ratio=30.0,
        rotor_inertia=2.0e-6,
    )
    assert again == motor
    assert 0.0 < motor.gear_efficiency < 1.0


def test_reflected_inertia_is_part_of_the_wheel_inertia():
    motor = MOTOR.replace(rotor_inertia=1e-5)
    assert motor.reflected_inertia == pytest.approx(2 * 900 * 1e-5, rel=SAME_FORMULA)
    assert motor.with_rotors(PARAMS).I == pytest.approx(PARAMS.I + 0.018, rel=SAME_FORMULA)
    heavy = MOTOR.replace(rotor_inertia=1e-4)  # 0.18 kg m^2 > the paper's I = 0.09
    with pytest.raises(ValueError, match=r"^the robot's I \(0.09 kg m\^2\) must include"):
        LoopSpec(params=PARAMS, controller=LFB, t_final=1.0, motor=heavy)
    LoopSpec(params=heavy.with_rotors(PARAMS), controller=LFB, t_final=1.0, motor=heavy)


@pytest.mark.parametrize(
    "change, words",
    [
        ({"resistance": 0.0}, "resistance (winding resistance, ohm) must be a finite number in (0"),
        ({"gear_efficiency": 1.5}, "gear_efficiency (gear efficiency, 1) must be"),
        ({"inductance": -1e-3}, "inductance (winding inductance, H) must be a finite number in [0"),
        ({"supply_voltage": "12"}, "supply_voltage (supply voltage, V)"),
        ({"current_limit": math.nan}, "current_limit (driver current limit, A)"),
    ],
)
def test_bad_motor_values_name_the_field_unit_and_range(change, words):
    with pytest.raises(ValueError) as info:
        MOTOR.replace(**change)
    assert str(info.value).startswith(words) and "\n" not in str(info.value)


def test_motor_table_from_a_robot_file(tmp_path):
    path = tmp_path / "robot.toml"
    path.write_text('base = "paper"\n[motor]\nbase = "pololu_37d_30"\nsupply_voltage = 7.4\n')
    assert load_params(path) == PARAMS
    motor = load_motor(path)
    assert motor == MOTOR_PRESETS["pololu_37d_30"].replace(supply_voltage=7.4)
    plain = tmp_path / "plain.toml"
    plain.write_text('base = "paper"\n')
    assert load_motor(plain) is None


@pytest.mark.parametrize(
    "table, words",
    [
        ({"base": "nope"}, "[motor] base must be one of"),
        ({"resistance": 1.0}, "[motor] missing keys"),
        ({"base": "pololu_37d_30", "volts": 3}, "[motor] unknown keys ['volts']"),
        ({"base": "pololu_37d_30", "resistance": -1}, "[motor] resistance (winding resistance"),
        ([1, 2], "[motor] must be a table of parameters"),
    ],
)
def test_bad_motor_tables_are_one_line_errors(table, words):
    with pytest.raises(ValueError) as info:
        motor_from_table(table, "robot file x.toml")
    message = str(info.value)
    assert message.startswith("robot file x.toml: ") and words in message
    assert "\n" not in message


# Strong enough never to saturate the paper's robot on this run (checked below).
STRONG = MotorModel(*(0.5, 0.5, 0.5, 20.0, 0.9, 1e3, 2e3))  # Kt, Ke, R, N, eta, I max, V


def test_an_unsaturated_motor_without_inertia_delivers_the_continuous_law():
    """Continuous: the driver gives the requested torque at every stage, so the loop is the
    loop without a motor."""
    common = dict(params=PARAMS, controller=LFB, initial_state=START, t_final=2.0)
    plain = simulate(**common, engine="numpy")
    driven = simulate(**common, motor=STRONG, engine="numpy")
    assert driven.status == SimStatus.COMPLETED and not np.any(driven.saturated)
    assert driven.meta["motor"] == STRONG.to_dict() and driven.meta["engine"] == "numpy"
    assert np.max(np.abs(driven.state - plain.state)) < EQUIVALENT_FORMULATIONS


def test_a_sampled_driver_holds_the_voltage_and_the_back_emf_moves_the_torque():
    """Sampled: at each control instant the torque is the law's request; inside the period the
    voltage is held, so the torque changes by -2 eta N Kt Ke N / R times the change of the
    relative wheel speed (the back-EMF acts as a damper between instants)."""
    run = dict(params=PARAMS, controller=LFB, initial_state=START, t_final=0.5)
    traj = simulate(**run, control_period=0.01, motor=STRONG)
    assert not np.any(traj.saturated)
    per = 10
    instants = np.arange(0, 50) * per
    law = LFB(traj.state[instants]).torque
    np.testing.assert_allclose(traj.torque[instants], law, rtol=1e-9, atol=1e-9)
    w = traj.state[:, 1] / PARAMS.r - traj.state[:, 3]
    held_from = (np.arange(len(w)) // per) * per
    damping = STRONG.wheel_torque_per_amp * STRONG.back_emf_per_wheel_speed / STRONG.resistance
    drift = traj.torque - traj.torque[held_from]
    np.testing.assert_allclose(drift, -damping * (w - w[held_from]), rtol=1e-9, atol=1e-9)


def test_the_applied_torque_stays_inside_the_motor_envelope():
    """A weak motor on the paper's robot: every recorded torque lies under the line
    2 eta N Kt (V - Ke N |w|) / R of the relative wheel speed w, and the limit is reported."""
    weak = MOTOR.replace(supply_voltage=24.0, current_limit=5.0)
    traj = simulate(
        params=PARAMS,
        controller=LFB,
        initial_state=[0.0, 0.0, math.radians(5.0), 0.0],
        t_final=1.0,
        control_period=0.005,
        motor=weak,
    )
    ok = np.isfinite(traj.torque)
    w = traj.state[ok, 1] / PARAMS.r - traj.state[ok, 3]
    envelope = np.minimum(
        weak.wheel_torque_per_amp * (24.0 + weak.back_emf_per_wheel_speed * np.abs(w)) / 2.0,
        weak.wheel_torque_per_amp * 5.0,
    )
    assert np.all(np.abs(traj.torque[ok]) <= envelope * (1 + SAME_FORMULA))
    assert np.any(traj.saturated)


def test_a_small_inductance_is_close_to_none():
    common = dict(params=PARAMS, controller=LFB, initial_state=START, t_final=1.0)
    instant = simulate(**common, motor=STRONG)
    lagged = simulate(**common, motor=STRONG.replace(inductance=1e-5))  # L/R = 20 us << dt
    assert lagged.status == SimStatus.COMPLETED
    gap = np.max(np.abs(lagged.state - instant.state))
    assert 0 < gap < INDUCTANCE_STEP_HOLD * np.max(np.abs(instant.state))


def test_the_reference_method_refuses_the_motor_with_a_reason():
    common = dict(params=PARAMS, controller=LFB, initial_state=START, t_final=0.1, motor=MOTOR)
    with pytest.raises(ValueError, match="motor and estimator run with method=.rk4. only"):
        simulate(**common, method="reference")
    assert simulate(**common).meta["engine"] == "c"  # auto: libtwr has the motors
    with pytest.raises(ValueError, match="motor must be a twr.hardware.motor.MotorModel"):
        LoopSpec(params=PARAMS, controller=LFB, t_final=1.0, motor={"resistance": 1.0})
