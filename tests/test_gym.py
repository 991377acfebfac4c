"""twr/Balance-v0: Gymnasium's checker passes, an episode driven by the LFB law through the
environment is twr.simulate's trajectory, the vector environment is a batch of single ones,
and bad options get one-line errors."""

import math
import warnings

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import twr
import twr.interop.gym
from tolerances import ENV_VS_SIMULATE
from twr.design import design_lfb
from twr.interop.gym import ENV_ID, BalanceEnv, BalanceVectorEnv
from twr.plants.model import holding_torque

PAPER = twr.preset("paper")
LFB = twr.LFBController(PAPER, design_lfb(PAPER, math.radians(60)))
#: Gymnasium recommends actions normalised to [-1, 1]; this environment's action is the wheel
#: torque in N m (its documented unit), so that one recommendation is expected.
NORMALISED_ACTION_ADVICE = "recommend using a symmetric and normalized space"


def _check(env):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env, skip_render_check=False)
    others = [str(w.message) for w in caught if NORMALISED_ACTION_ADVICE not in str(w.message)]
    assert others == []


@pytest.mark.parametrize(
    "options",
    [{}, {"observation": "sensor", "noise": (0.0, 0.01, 0.005, 0.02), "delay": 2}],
    ids=["state", "sensor-noise-delay"],
)
def test_check_env_passes(options):
    env = gymnasium.make(ENV_ID, render_mode="rgb_array", **options)
    _check(env.unwrapped)
    frame = env.unwrapped.render()
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3
    assert frame.std() > 0  # something is drawn


def test_spaces_have_the_robot_limit_and_bounds():
    env = gymnasium.make(ENV_ID, torque_limit=120.0)
    assert env.action_space.high[0] == 120.0 and env.action_space.low[0] == -120.0
    default = BalanceEnv()
    assert default.action_space.high[0] == pytest.approx(
        float(holding_torque(PAPER, math.radians(60.0)))
    )
    assert np.all(np.isfinite(default.observation_space.high))
    assert default.observation_space.high[2] == pytest.approx(math.pi)


def _lfb_episode(env, x0, n_periods):
    obs, _ = env.reset(seed=0, options={"state": x0})
    states = [env.unwrapped.state]
    for _ in range(n_periods):
        torque = LFB(obs, env.unwrapped.config.speed_ref).torque
        obs, _, terminated, truncated, _ = env.step(np.array([torque]))
        states.append(env.unwrapped.state)
        assert not (terminated or truncated)
    return np.array(states)


@pytest.mark.parametrize("delay, limit", [(0, 50.0), (3, 60.0)])
def test_lfb_episode_through_the_env_equals_simulate(delay, limit):
    x0 = [0.0, 0.0, math.radians(25.0), 0.2]
    ref, rate = 0.3, 100.0
    env = gymnasium.make(
        ENV_ID, start=None, torque_limit=limit, speed_ref=ref, control_rate=rate, delay=delay
    )
    states = _lfb_episode(env, x0, 200)
    sensor = twr.hardware.sensing.SensorModel(delay_periods=delay) if delay else None
    traj = twr.simulate(
        params=PAPER,
        controller=LFB,
        initial_state=x0,
        t_final=2.0,
        dt=0.002,
        speed_ref=ref,
        torque_limit=limit,
        control_period=1.0 / rate,
        sensor=sensor,
        record_every=5,
    )
    assert traj.status == twr.SimStatus.COMPLETED
    assert np.any(traj.saturated)  # the limit is active at the start: it is tested too
    np.testing.assert_allclose(states, traj.state, rtol=0, atol=ENV_VS_SIMULATE)


def test_vector_env_equals_single_envs_and_resets_fallen_robots():
    n = 4
    vec = gymnasium.make_vec(ENV_ID, num_envs=n, vectorization_mode="vector_entry_point")
    assert isinstance(vec.unwrapped, BalanceVectorEnv)
    starts = np.array([[0, 0, math.radians(a), 0] for a in (5.0, -10.0, 20.0, 80.0)])
    obs, _ = vec.reset(seed=3, options={"states": starts})
    singles = [BalanceEnv() for _ in range(n)]
    single_obs = [e.reset(options={"state": s})[0] for e, s in zip(singles, starts, strict=True)]
    np.testing.assert_array_equal(obs, np.array(single_obs))
    rng = np.random.default_rng(0)
    fell_at, reset_seen = None, False
    for k in range(60):
        # the LFB law (torque 0 beyond its singular tilt) plus a random disturbance
        actions = LFB(obs).torque[:, None] + rng.uniform(-5.0, 5.0, size=(n, 1))
        obs, rewards, term, trunc, _ = vec.step(actions)
        for i in range(3):  # the upright three follow their single twins exactly
            o, r, t, _, _ = singles[i].step(actions[i])
            np.testing.assert_array_equal(obs[i], o)
            assert rewards[i] == r and term[i] == t
        if term[3] and fell_at is None:
            fell_at = k
        elif fell_at is not None and k == fell_at + 1:
            # next-step autoreset: a fresh start inside the start box, reward 0
            assert rewards[3] == 0.0 and not term[3]
            assert abs(obs[3][2]) <= math.radians(10.0)
            reset_seen = True
    assert fell_at is not None and reset_seen
    assert not np.any(trunc)


def test_episodes_are_truncated_by_the_time_limit():
    env = gymnasium.make(ENV_ID, max_episode_steps=5)
    env.reset(seed=0, options={"state": [0.0, 0.0, 0.0, 0.0]})
    flags = [env.step(np.zeros(1))[3] for _ in range(5)]
    assert flags == [False] * 4 + [True]


@pytest.mark.parametrize(
    "options, message",
    [
        ({"plant": "wheelie"}, "plant must be one of"),
        ({"control_rate": 1e-9}, "at most 100000 RK4 steps per control period"),
        ({"control_rate": 1e300}, "control_rate must be a finite number in"),
        ({"control_rate": True}, "control_rate must be a finite number"),
        ({"dt": 1e-300}, "at most 100000 RK4 steps"),
        ({"dt": "0.002"}, "dt must be a finite number"),
        ({"delay": True}, "delay must be an integer in [0, 1000]"),
        ({"observation": "pixels"}, "observation must be one of"),
        ({"control_rate": 300.0}, "control_rate must make"),
        ({"noise": (0, 0, -1, 0)}, "noise must be 4 finite numbers >= 0"),
        ({"delay": -1}, "delay must be an integer in [0, 1000]"),
        ({"torque_limit": 0}, "torque_limit must be a finite number > 0 N m"),
        ({"start": {"halfwidth": (0, 0, 2.0, 0)}}, "below fall_angle"),
    ],
)
def test_bad_options_are_one_line_errors(options, message):
    with pytest.raises(ValueError, match=message.replace("[", r"\[").replace("]", r"\]")):
        BalanceEnv(**options)


def test_the_vector_env_benchmark_reports_consistent_rates():
    from twr.bench.ecosystem import vector_env_throughput

    r = vector_env_throughput(num_envs=2, n_steps=3)
    assert r["speedup"] == pytest.approx(
        r["vector_env_steps_per_s"] / r["sync_vector_env_steps_per_s"]
    )


def test_robot_file_and_sensor_readings(tmp_path):
    robot = PAPER.replace(M=60.0, r=0.25)
    path = tmp_path / "robot.toml"
    twr.save_params(robot, path)
    env = BalanceEnv(robot=str(path), observation="sensor")
    assert env.config.params == robot
    assert env.action_space.high[0] == pytest.approx(
        float(holding_torque(robot, math.radians(60.0)))
    )
    state = [0.5, 1.0, 0.1, -0.2]
    obs, _ = env.reset(seed=0, options={"state": state})
    # encoder angle and rate are travel and speed over the wheel radius; the IMU reads pitch
    np.testing.assert_array_equal(obs, [0.5 / 0.25, 1.0 / 0.25, 0.1, -0.2])


def test_a_bad_start_state_is_a_one_line_error():
    with pytest.raises(ValueError, match=r"the start must be 1 x 4 finite numbers"):
        BalanceEnv().reset(options={"state": [0.0, 1.0]})
    with pytest.raises(ValueError, match=r"the start must be 3 x 4 finite numbers"):
        BalanceVectorEnv(3).reset(options={"states": np.zeros((2, 4))})


def test_the_robot_file_s_plant_is_the_plant_simulated(tmp_path):
    """A robot file with plant = "reaction" was run on the paper's plant: the environment
    takes the file's plant (an explicit plant still wins) and follows twr.simulate on it."""
    path = tmp_path / "robot.toml"
    twr.save_params(PAPER, path)
    text = path.read_text()
    path.write_text(text.replace("[robot]\n", '[robot]\nplant = "paper"\n', 1))
    assert BalanceEnv(robot=str(path)).config.plant == "paper"  # not the files' default
    path.write_text(text.replace("[robot]\n", '[robot]\nplant = "reaction"\n', 1))
    env = gymnasium.make(ENV_ID, robot=str(path), start=None)
    assert env.unwrapped.config.plant == "reaction"
    assert BalanceEnv(robot=str(path), plant="paper").config.plant == "paper"
    law = twr.LQRController.lqr(PAPER, plant="reaction")
    x0 = [0.0, 0.0, math.radians(10.0), 0.0]
    obs, _ = env.reset(seed=0, options={"state": x0})
    states = [env.unwrapped.state]
    for _ in range(100):
        obs, _, terminated, _, _ = env.step(np.array([law(obs).torque]))
        states.append(env.unwrapped.state)
        assert not terminated
    traj = twr.simulate(params=PAPER, controller=law, initial_state=x0, t_final=1.0, dt=0.002,
                        plant="reaction", control_period=0.01, record_every=5,
                        torque_limit=env.unwrapped.config.torque_limit)  # fmt: skip
    np.testing.assert_allclose(states, traj.state, rtol=0, atol=ENV_VS_SIMULATE)
    paper = twr.simulate(params=PAPER, controller=law, initial_state=x0, t_final=1.0, dt=0.002,
                         control_period=0.01, record_every=5,
                         torque_limit=env.unwrapped.config.torque_limit)  # fmt: skip
    assert np.abs(np.array(states) - paper.state).max() > 100 * ENV_VS_SIMULATE


@pytest.mark.parametrize("action", [np.array([np.nan]), np.array([np.inf]), np.zeros(2),
                                    np.zeros((2, 1)), "1.0", None])  # fmt: skip
def test_a_bad_action_is_refused_not_guessed(action):
    env = BalanceEnv()
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"action must be 1 finite torque \(N m\)"):
        env.step(action)
    vec = BalanceVectorEnv(3)
    vec.reset(seed=0)
    with pytest.raises(ValueError, match=r"action must be 3 finite torques"):
        vec.step(np.full((3, 1), np.nan) if action is not None else np.zeros(2))


def test_unknown_reset_options_and_huge_batches_are_refused():
    with pytest.raises(ValueError, match=r"reset options: unknown keys \['states'\]"):
        BalanceEnv().reset(options={"states": [[0.0] * 4]})
    with pytest.raises(ValueError, match=r"reset options: unknown keys \['state'\]"):
        BalanceVectorEnv(2).reset(options={"state": [0.0] * 4})
    for n in (10**9, 0, True, 2.0):
        with pytest.raises(ValueError, match=r"num_envs must be an integer in \[1, 100000\]"):
            BalanceVectorEnv(n)
