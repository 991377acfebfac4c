"""The hobby preset: a 1.4 kg robot on Pololu 37D gear motors (docs/hardware.md)."""

import math

import numpy as np
import pytest

from tolerances import CONVERGED_PITCH_DEG, SAME_FORMULA
from twr import LFBController, RobotParams, SimStatus, preset, simulate
from twr.design import design_lfb
from twr.hardware.motor import MOTOR_PRESETS, PRESET_MOTORS

HOBBY = preset("hobby")
MOTOR = PRESET_MOTORS["hobby"]


def test_the_hobby_robot_is_a_hobby_robot():
    """About 1-2 kg, wheels of a few cm, a 6-12 V motor; its I holds the reflected rotors."""
    assert 1.0 <= HOBBY.M + HOBBY.m <= 2.0 and 0.02 <= HOBBY.r <= 0.06
    assert 6.0 <= MOTOR.supply_voltage <= 12.0 and MOTOR is MOTOR_PRESETS["pololu_37d_30"]
    assert RobotParams(**HOBBY.to_dict()) == HOBBY  # validates
    wheels = 0.5 * HOBBY.m * HOBBY.r**2
    assert HOBBY.I == pytest.approx(wheels + MOTOR.reflected_inertia, rel=1e-3)
    MOTOR.check_robot(HOBBY)


def _run(theta_tilde_deg, pitch0_deg, motor, t_final=5.0):
    lfb = LFBController(HOBBY, design_lfb(HOBBY, math.radians(theta_tilde_deg)))
    return simulate(
        params=HOBBY,
        controller=lfb,
        initial_state=[0.0, 0.0, math.radians(pitch0_deg), 0.0],
        t_final=t_final,
        control_period=0.005,
        motor=motor,
    )


@pytest.mark.parametrize("pitch0_deg", [5.0, 10.0, 20.0])
def test_the_designed_lfb_balances_the_hobby_robot_on_its_motors(pitch0_deg):
    """LFB designed for a 60 degree certified tilt, at 200 Hz, through the 12 V motors: upright
    after 5 s, the torque never above the motors' stall torque."""
    traj = _run(60.0, pitch0_deg, MOTOR)
    assert traj.status == SimStatus.COMPLETED
    assert abs(math.degrees(traj.state[-1, 2])) < 100 * CONVERGED_PITCH_DEG
    assert np.nanmax(np.abs(traj.torque)) <= MOTOR.stall_torque * (1 + SAME_FORMULA)


def test_the_motors_speed_limit_makes_a_fast_design_fall():
    """The 86 degree design drives at 2 m/s from a 5 degree start; the motors' no-load speed is
    1.6 m/s at the wheel rim, so with the motors the robot falls (it balances without)."""
    assert MOTOR.no_load_speed * HOBBY.r < 1.7
    ideal = _run(86.0, 5.0, None)
    assert ideal.status == SimStatus.COMPLETED
    assert np.nanmax(np.abs(ideal.state[:, 1])) > MOTOR.no_load_speed * HOBBY.r
    assert _run(86.0, 5.0, MOTOR).status == SimStatus.FELL


def test_a_hobby_robot_file_on_the_reaction_plant_takes_the_default_tilt(tmp_path, capsys):
    """A robot file of the hobby robot with no plant key is on the reaction plant; its LFB
    law designs for the default tilt (89 degrees, k1 below 1) and for 70 degrees, and runs."""
    import json

    from tools import run_cli
    from twr.controllers.lfb_reaction import k1_for_theta_tilde

    robot = tmp_path / "hobby.toml"
    robot.write_text('base = "hobby"\n')
    for extra, tilt in (((), 89.0), (("--theta-tilde", "70"), 70.0)):
        code, out, err = run_cli(capsys, "simulate", "--controller", "lfb", "--file", str(robot),
                                 "--pitch0", "30", "--t-final", "3", "--json", *extra)  # fmt: skip
        assert code == 0, err
        data = json.loads(out)
        assert data["plant"] == "reaction" and data["status"] == "completed"
        assert data["theta_tilde_deg"] == pytest.approx(tilt)
        assert data["k1"] == pytest.approx(k1_for_theta_tilde(math.radians(tilt), HOBBY))
        assert data["k1"] < 1.0 and abs(data["final_pitch_error_deg"]) < 1.0
    code, out, _ = run_cli(capsys, "region", "--file", str(robot), "--pitch0", "65", "--json")
    assert code == 0 and json.loads(out)["certified"] is True
