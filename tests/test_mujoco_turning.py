"""The 3-D MuJoCo model (twr.sim.mujoco_turning) as the turning plant's independent physics:
the generated model's masses and inertias, and agreement with eqs. T1-T3 (DOP853) spinning in
place, in an open-loop turn while pitching, in a steady turn's lean and wheel loads, and at the
inner wheel's lift-off."""

import math

import numpy as np
import pytest

from tolerances import (
    MUJOCO_NORMAL_FORCE,
    MUJOCO_PITCH,
    MUJOCO_STICK_SLIP_M,
    MUJOCO_YAW_RATE,
    SAME_FORMULA,
)
from tools import dop853_samples, in_ci
from twr import preset
from twr.hardware import contact_turning as C
from twr.plants import turning as T

try:
    import mujoco  # noqa: F401
except ImportError:  # pragma: no cover - depends on the machine
    if in_ci():
        pytest.fail("mujoco not installed (install: pip install mujoco); CI=true requires it")
    pytest.skip("mujoco not installed (install: pip install mujoco)", allow_module_level=True)

from twr.sim import mujoco_turning as MT  # noqa: E402

ROBOTS = ["paper", "hobby"]
#: A torque scale per robot (N m): the hobby robot's motors are a hundredth of the paper's.
TORQUE = {"paper": 1.0, "hobby": 0.01}


def _robot(name):
    return MT.rigid_wheel_params(preset(name))


def _plant_run(params, state0, t_eval, torques):
    return dop853_samples(lambda t, x: T.derivatives(params, x, *torques(t)), state0, t_eval)


def test_the_model_has_the_robot_s_masses_inertias_and_track():
    params = _robot("paper")
    robot = MT.MujocoTurningRobot(preset("paper"), 1.0)
    assert robot.params == params and robot.params.Iwd == pytest.approx(params.I / 2)
    model = robot.model
    chassis, left, right = (model.body(n).id for n in ("chassis", "wheel_left", "wheel_right"))
    assert model.body_mass[chassis] == pytest.approx(params.M, rel=SAME_FORMULA)
    np.testing.assert_allclose(
        model.body_inertia[chassis], [params.Ixx, params.Ip, params.Izz], rtol=SAME_FORMULA
    )
    assert model.body_ipos[chassis][2] == pytest.approx(params.l, rel=SAME_FORMULA)
    wheels = model.body_inertia[[left, right]].sum(axis=0)
    np.testing.assert_allclose(wheels, [params.Iwd, params.I, params.Iwd], rtol=SAME_FORMULA)
    assert model.body_mass[left] + model.body_mass[right] == pytest.approx(params.m)
    assert model.body_pos[left][1] == pytest.approx(params.d)
    assert model.body_pos[right][1] == pytest.approx(-params.d)


def test_a_robot_with_rigid_wheels_is_built_as_it_is():
    params = preset("paper").replace(Iwd=0.06)
    assert MT.rigid_wheel_params(params) is params


@pytest.mark.parametrize("name", ROBOTS)
def test_reset_and_state_are_inverse(name):
    robot = MT.MujocoTurningRobot(_robot(name), 1.0)
    state = np.array([0.3, 0.5, 0.05, 0.1, 0.3, 1.0, 0.2, -0.1])
    robot.reset(state)
    np.testing.assert_allclose(robot.state(), state, atol=1e-12)


@pytest.mark.parametrize("name", ROBOTS)
def test_spinning_in_place_agrees_with_the_turning_plant(name):
    params, tau = _robot(name), 0.2 * TORQUE[name]
    run = MT.run_turning(
        params, mu=1.0, initial_state=np.zeros(8), t_final=0.5, torque_fn=lambda t: (-tau, tau)
    )
    ref = _plant_run(params, np.zeros(8), run.t, lambda t: (-tau, tau))
    assert run.status == "completed"
    # psiddot = d Delta / (r J(0)): the yaw rate grows linearly, nothing else moves
    assert run.state[-1, T.PSIDOT] > 0.1
    assert np.max(np.abs(run.state[:, T.PSIDOT] - ref[:, T.PSIDOT])) < MUJOCO_YAW_RATE
    assert np.max(np.abs(run.state[:, T.THETA])) < MUJOCO_PITCH
    assert np.max(np.abs(run.state[:, [T.S, T.POSE_X, T.POSE_Y]])) < MUJOCO_STICK_SLIP_M


@pytest.mark.parametrize("name", ROBOTS)
def test_an_open_loop_turn_while_falling_agrees_with_the_turning_plant(name):
    params, k = _robot(name), TORQUE[name]

    def torques(t):
        return (0.5 * k * math.sin(3.0 * t), -0.3 * k)

    state0 = np.array([0.0, 0.5, 0.05, 0.1, 0.3, 1.0, 0.2, -0.1])
    run = MT.run_turning(params, mu=1.0, initial_state=state0, t_final=0.4, torque_fn=torques)
    ref = _plant_run(params, state0, run.t, torques)
    assert run.status == "completed"
    assert abs(run.state[-1, T.THETA] - state0[T.THETA]) > 0.02  # it did fall some way
    assert np.max(np.abs(run.state[:, T.THETA] - ref[:, T.THETA])) < MUJOCO_PITCH
    assert np.max(np.abs(run.state[:, T.PSIDOT] - ref[:, T.PSIDOT])) < MUJOCO_YAW_RATE
    pose = [T.S, T.POSE_X, T.POSE_Y]
    assert np.max(np.abs(run.state[:, pose] - ref[:, pose])) < MUJOCO_STICK_SLIP_M


@pytest.mark.parametrize(("name", "speed", "yaw_rate"), [("paper", 1.0, 3.0), ("hobby", 0.5, 4.0)])
def test_a_steady_turn_holds_its_lean_and_loads_the_wheels_as_predicted(name, speed, yaw_rate):
    params = _robot(name)
    turn = C.steady_turn(params, speed, yaw_rate)
    state0 = np.array([0.0, speed, turn.pitch_rad, 0.0, 0.0, yaw_rate, 0.0, 0.0])
    held = (turn.tau_left_Nm, turn.tau_right_Nm)
    # the upright turn is unstable: 0.1 s keeps the drift of the soft contact's start small
    run = MT.run_turning(
        params, mu=1.0, initial_state=state0, t_final=0.1, torque_fn=lambda t: held
    )
    assert run.status == "completed"
    assert np.max(np.abs(run.state[:, T.THETA] - turn.pitch_rad)) < MUJOCO_PITCH
    assert np.max(np.abs(run.state[:, T.PSIDOT] - yaw_rate)) < MUJOCO_YAW_RATE
    inner = 0 if turn.inner_wheel == "left" else 1
    normal_inner, normal_outer = run.normal_N[-1, inner], run.normal_N[-1, 1 - inner]
    assert normal_inner == pytest.approx(turn.normal_force_inner_N, rel=MUJOCO_NORMAL_FORCE)
    assert normal_outer == pytest.approx(turn.normal_force_outer_N, rel=MUJOCO_NORMAL_FORCE)
    # twr's side-friction demand is the least any split of the side force needs
    assert run.friction_demand[-1].max() >= turn.side_friction_demand * (1 - MUJOCO_NORMAL_FORCE)


@pytest.mark.parametrize("name", ROBOTS)
def test_the_inner_wheel_lifts_off_past_the_predicted_turn_rate(name):
    params, speed = _robot(name), 1.0
    limit = C.liftoff_turn_rate(params, speed)
    outcomes = {}
    for factor in (0.9, 1.1):
        state0 = np.array([0.0, speed, 0.0, 0.0, 0.0, factor * limit, 0.0, 0.0])
        run = MT.run_turning(
            params, mu=5.0, initial_state=state0, t_final=0.05, torque_fn=lambda t: (0.0, 0.0)
        )
        outcomes[factor] = run.status
    assert outcomes == {0.9: "completed", 1.1: "lifted_off"}


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"initial_state": [0.0] * 6}, r"initial_state must be 8 finite numbers"),
        ({"initial_state": [0, 0, math.nan, 0, 0, 0, 0, 0]}, r"initial_state must be 8 finite"),
        ({"initial_state": [0, 0, 2.0, 0, 0, 0, 0, 0]}, r"theta must be within the fall angle"),
        ({"t_final": math.inf}, r"t_final must be a finite number in \(0, 10000\] s"),
        ({"t_final": 1e4, "timestep": 1e-6}, r"more than 1e\+08"),
        ({"mu": -1.0}, r"mu .* must be a finite number in \(0, 100\]"),
        ({"timestep": 0.5}, r"timestep must be a finite number in \[1e-06, 0.01\] s"),
        ({"record_every": 0}, r"record_every must be an integer in \[1, "),
    ],
)
def test_bad_input_is_refused_naming_the_field(kwargs, message):
    call = {"mu": 1.0, "initial_state": np.zeros(8), "t_final": 0.01, **kwargs}
    with pytest.raises(ValueError, match=message):
        MT.run_turning(preset("paper"), torque_fn=lambda t: (0.0, 0.0), **call)


def test_a_planar_robot_without_the_turning_fields_is_refused_by_name():
    planar = preset("paper").replace()
    params = type(planar)(**planar.to_dict())
    with pytest.raises(ValueError, match=r"the 3-D MuJoCo model needs the turning parameters"):
        MT.mjcf_turning(params, 1.0)
