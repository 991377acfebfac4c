"""simulate(): integrator accuracy and order, statuses of a batch, sampling, saturation,
validation and saving."""

import math

import numpy as np
import pytest

from tolerances import MEASURABLE_CHANGE, RK4_VS_REFERENCE, SAME_FORMULA
from tools import in_ci
from twr import LFBController, LFBGains, LQRController, SimStatus, preset, simulate
from twr.sim.c import binding as cengine
from twr.sim.simulate import load_npz

PARAMS = preset("paper")
LFB = LFBController(PARAMS, LFBGains(k1=30.0, kd=2.0, kv=0.5, kw=0.3))
LQR = LQRController.lqr(PARAMS)
START = [0.0, 0.0, math.radians(30.0), 0.0]


@pytest.fixture(params=["numpy", "c"])
def engine(request):
    """Each fixed-step engine in turn; the C one skips (fails under CI) when it is not built."""
    if request.param == "c" and not cengine.available():
        message = "the C extension is not built (install: pip install -e .)"
        if in_ci():
            pytest.fail(f"{message}; CI=true requires it")
        pytest.skip(message)
    return request.param


def _run(**kw):
    args = dict(
        params=PARAMS, controller=LFB, initial_state=START, t_final=2.0, dt=1e-3, speed_ref=0.3
    )
    args.update(kw)
    return simulate(**args)


def test_rk4_converges_at_fourth_order(engine):
    reference = _run(method="reference", dt=0.04, rtol=1e-12, atol=1e-14).state[-1]
    errors = [
        np.max(np.abs(_run(dt=dt, engine=engine).state[-1] - reference))
        for dt in (0.04, 0.02, 0.01)
    ]
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all((orders > 3.7) & (orders < 4.3)), orders


@pytest.mark.parametrize("controller", [LFB, LQR], ids=["lfb", "lqr"])
def test_rk4_matches_the_adaptive_reference(controller, engine):
    rk4 = _run(controller=controller, engine=engine)
    ref = _run(controller=controller, method="reference")
    assert rk4.status == ref.status == SimStatus.COMPLETED
    assert np.max(np.abs(rk4.state - ref.state)) < RK4_VS_REFERENCE
    assert np.max(np.abs(rk4.torque - ref.torque)) < RK4_VS_REFERENCE * PARAMS.torque_scale


def test_one_failing_member_never_stops_the_batch(engine):
    ctrl = LFBController(PARAMS, LFBGains(k1=4.0, kd=1.0, kv=1.0, kw=0.3))  # theta_tilde = 60
    starts = np.array(
        [
            [0.0, 0.0, math.radians(20.0), 0.0],  # converges
            [0.0, 0.0, math.radians(89.0), 3.0],  # beyond theta_tilde and spinning: fails
            [0.0, math.nan, 0.1, 0.0],  # non-finite from the start
            [0.0, 0.0, math.radians(-20.0), 0.0],  # converges
        ]
    )
    batch = simulate(
        params=PARAMS, controller=ctrl, initial_state=starts, t_final=3.0, dt=1e-3, engine=engine
    )
    assert batch.meta["engine"] == engine
    status = list(batch.status)
    assert status[0] == status[3] == SimStatus.COMPLETED
    assert status[1] in (SimStatus.FELL, SimStatus.SINGULAR)
    assert status[2] == SimStatus.NONFINITE and batch.end_time[2] == 0.0
    assert "fell" in batch.message[1] or "singular" in batch.message[1]
    # samples after a member's end are NaN, never garbage
    end = int(round(batch.end_time[1] / 1e-3))
    assert np.all(np.isnan(batch.state[1, end + 1 :]))
    assert np.all(np.isfinite(batch.state[1, : end + 1]))
    # the survivors are exactly what they are when simulated alone
    alone = simulate(
        params=PARAMS, controller=ctrl, initial_state=starts[0], t_final=3.0, engine=engine
    )
    np.testing.assert_allclose(batch[0].state, alone.state, rtol=0, atol=SAME_FORMULA)


def test_falling_is_detected_without_control(engine):
    ctrl = LQRController(PARAMS, [0.0, 0.0, 0.0])
    traj = simulate(
        params=PARAMS, controller=ctrl, initial_state=[0, 0, 0.1, 0], t_final=5.0, engine=engine
    )
    assert traj.status == SimStatus.FELL
    assert abs(traj.theta[np.isfinite(traj.theta)][-1]) >= math.pi / 2
    assert 0.5 < traj.end_time < 5.0


def test_sampled_control_holds_the_torque_and_matches_the_reference(engine):
    rk4 = _run(control_period=0.01, engine=engine)
    ref = _run(control_period=0.01, method="reference")
    blocks = rk4.torque[:-1].reshape(-1, 10)
    assert np.all(blocks == blocks[:, :1])
    assert not np.all(blocks[1:, 0] == blocks[:-1, 0])
    assert np.max(np.abs(rk4.state - ref.state)) < RK4_VS_REFERENCE
    # sampling at 100 Hz changes the trajectory measurably
    assert np.max(np.abs(rk4.state - _run().state)) > MEASURABLE_CHANGE
    with pytest.raises(ValueError, match="control_period must be a positive multiple of dt"):
        _run(control_period=0.0015)


def test_torque_limit_saturates_and_is_flagged(engine):
    traj = _run(torque_limit=20.0, engine=engine)
    assert np.nanmax(np.abs(traj.torque)) <= 20.0
    assert traj.saturated[0] and not traj.saturated[-1]
    free = _run()
    assert abs(free.torque[0]) > 20.0


def test_record_every_decimates_the_output(engine):
    full, every = _run(engine=engine), _run(record_every=10, engine=engine)
    np.testing.assert_array_equal(every.t, full.t[::10])
    np.testing.assert_allclose(every.state, full.state[::10], rtol=0, atol=SAME_FORMULA)


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        (dict(t_final=-1.0), "t_final must be a finite number > 0"),
        (dict(dt=math.nan), "dt must be a finite number > 0"),
        (dict(dt=5.0), "dt must be at most t_final"),
        (dict(method="euler"), "method must be one of"),
        (dict(torque_limit=0.0), "torque_limit must be a finite number > 0"),
        (dict(initial_state=[0.0, 0.1]), "initial_state must have shape"),
        (dict(speed_ref=math.inf), "speed_ref must be a finite number"),
        (dict(record_every=0), "record_every must be an integer >= 1"),
        (dict(engine="gpu"), "engine must be one of"),
        (dict(plant="cart"), "plant must be one of"),
        (dict(fall_angle=0.0), "fall_angle must be a finite number > 0"),
    ],
)
def test_bad_arguments_are_named(changes, message):
    with pytest.raises(ValueError, match=message):
        _run(**changes)


def test_save_and_load(tmp_path):
    traj = _run(t_final=0.1)
    traj.to_npz(tmp_path / "t.npz")
    back = load_npz(tmp_path / "t.npz")
    np.testing.assert_array_equal(back.state, traj.state)
    assert back.status == traj.status and back.message == traj.message
    traj.to_csv(tmp_path / "t.csv")
    data = np.genfromtxt(tmp_path / "t.csv", delimiter=",", names=True)
    np.testing.assert_array_equal(data["theta_rad"], traj.theta)
    np.testing.assert_array_equal(data["torque_Nm"], traj.torque)
    batch = simulate(params=PARAMS, controller=LFB, initial_state=[START, START], t_final=0.05)
    batch.to_csv(tmp_path / "b.csv")
    rows = np.genfromtxt(tmp_path / "b.csv", delimiter=",", names=True)
    assert set(rows["member"]) == {0, 1}
