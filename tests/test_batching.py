"""The batching adapters: each equals the unbatched plant, controller or limit it stands for,
and a batch of groups equals one run per group."""

import math

import numpy as np
import pytest

from tolerances import EQUIVALENT_FORMULATIONS, SAME_FORMULA
from twr import LFBController, LQRController, preset, simulate
from twr.design import design_lfb, lqr_family
from twr.plants.model import dynamics
from twr.sim.batching import (
    BATCH_ENGINE,
    Group,
    LinearGainBatch,
    MemberwiseController,
    PerMemberLimit,
    RobotBatch,
    simulate_groups,
)

PARAMS = preset("paper")
RNG = np.random.default_rng(11)
STATES = RNG.uniform(-0.5, 0.5, size=(6, 4))


def test_plant_batch_dynamics_equal_each_member_alone():
    plants = [PARAMS, PARAMS.replace(M=60.0), PARAMS.replace(l=0.4), PARAMS.replace(Ip=0.3)] * 2
    batch = RobotBatch.of(plants[:6])
    torques = RNG.uniform(-20, 20, size=6)
    together = dynamics(batch, STATES, torques)
    alone = [dynamics(p, x, t) for p, x, t in zip(plants[:6], STATES, torques, strict=True)]
    np.testing.assert_allclose(together, alone, rtol=0, atol=SAME_FORMULA)
    assert batch.to_dict()["M"][1] == 60.0


def test_linear_gain_batch_equals_the_lqr_law_row_by_row():
    lqrs = [lqr_family(PARAMS), lqr_family(PARAMS, q_speed=10.0)]
    rows = np.array([lqrs[i % 2].K for i in range(6)])
    torque = LinearGainBatch(rows)(STATES, 0.2).torque
    alone = [float(lqrs[i % 2](STATES[i], 0.2).torque) for i in range(6)]
    np.testing.assert_allclose(torque, alone, rtol=0, atol=EQUIVALENT_FORMULATIONS)


def test_memberwise_controller_and_per_member_limit_route_each_member():
    lfb = LFBController(PARAMS, design_lfb(PARAMS, math.radians(70)))
    lqr = lqr_family(PARAMS)
    assignment = [0, 1, 0, 1, 1, 0]
    mixed = MemberwiseController([lfb, lqr], assignment)
    torque = mixed(STATES).torque
    for i, j in enumerate(assignment):
        assert torque[i] == float((lfb, lqr)[j](STATES[i]).torque)
    limits = np.array([1.0, np.inf, 5.0, 1.0, np.inf, 2.0])
    limited = PerMemberLimit(mixed, limits)(STATES).torque
    np.testing.assert_array_equal(limited, np.clip(torque, -limits, limits))
    with pytest.raises(ValueError, match="assignment indices must be in"):
        MemberwiseController([lfb], [0, 1])


def test_simulate_groups_batch_equals_separate_runs():
    """The numpy batch of different plants, controllers and limits equals one run per group."""
    lfb = LFBController(PARAMS, design_lfb(PARAMS, math.radians(70)))
    lqr = lqr_family(PARAMS)
    heavy = PARAMS.replace(l=0.3)
    x0 = np.array([[0.0, 0.0, math.radians(20), 0.0], [0.0, 0.3, math.radians(-10), 0.1]])
    groups = [
        Group(lfb, x0),
        Group(lqr, x0, robot=heavy),
        Group(lqr, x0, torque_limit=30.0),
        Group(LQRController(PARAMS, lqr.K * 1.5), x0),
    ]
    kw = dict(t_final=1.0, dt=2e-3, record_every=5)
    batched = simulate_groups(PARAMS, groups, force_batch=True, **kw)
    for g, tb in zip(groups, batched, strict=True):
        ts = simulate(
            params=g.robot or PARAMS,
            controller=g.controller,
            initial_state=g.states,
            torque_limit=g.torque_limit,
            engine=BATCH_ENGINE,
            **kw,
        )
        # same formulas in another operation order (z @ K against a row-wise sum)
        assert np.allclose(tb.state, ts.state, rtol=0, atol=EQUIVALENT_FORMULATIONS, equal_nan=True)
        assert np.array_equal(tb.status, ts.status)


def test_groups_with_motors_run_on_c_per_group_and_with_instruments_as_one_batch(monkeypatch):
    """The C engine has the motor model: groups with a motor run one C call each (no random
    draws to keep in place); with instruments and an estimator they stay one numpy batch, so
    member i keeps the draws of its index in the whole batch."""
    import twr.sim.batching as batching
    from twr.hardware.estimators import KalmanFilter
    from twr.hardware.instruments import INSTRUMENT_PRESETS
    from twr.hardware.motor import PRESET_MOTORS
    from twr.sim.c import binding as cengine

    hobby = preset("hobby")
    calls = []

    def counted(**kw):
        calls.append(kw.get("engine"))
        return simulate(**kw)

    monkeypatch.setattr(batching, "simulate", counted)
    x0 = np.array([[0.0, 0.0, math.radians(10), 0.0]])
    laws = [LFBController(hobby, design_lfb(hobby, math.radians(60))), lqr_family(hobby)]
    kw = dict(t_final=0.2, dt=2.5e-3, control_period=5e-3, motor=PRESET_MOTORS["hobby"])
    runs = simulate_groups(hobby, [Group(c, x0) for c in laws], **kw)
    assert calls == ([None, None] if cengine.available() else [BATCH_ENGINE]) and len(runs) == 2
    alone = simulate(params=hobby, controller=laws[1], initial_state=x0, **kw)
    assert np.allclose(runs[1].state, alone.state, rtol=0, atol=EQUIVALENT_FORMULATIONS)
    calls.clear()
    sensed = dict(kw, instruments=INSTRUMENT_PRESETS["mpu6050"], estimator=KalmanFilter())
    runs = simulate_groups(hobby, [Group(c, x0) for c in laws], **sensed)
    assert calls == [BATCH_ENGINE] and len(runs) == 2


def test_plant_batch_and_linear_gain_batch_validate_input():
    with pytest.raises(ValueError):
        RobotBatch.of([])
    with pytest.raises(ValueError):
        LinearGainBatch(np.ones((2, 2)))
    assert len(RobotBatch.of([PARAMS, PARAMS.replace(M=50.0)])) == 2
