"""Pushes and slopes: the slope's equations from the Lagrangian (sympy), the push's velocity
jump against the angular momentum about the contact point, the statics of standing on a
slope, and RK4 against DOP853 through a push on a slope."""

import json
import math

import numpy as np
import pytest
import sympy as sp

import twr
from tolerances import EQUIVALENT_FORMULATIONS, RK4_VS_REFERENCE, SAME_FORMULA
from twr.controllers.lqr import LQRController
from twr.hardware.contact import contact_forces, wheel_traction
from twr.plants import PAPER, REACTION
from twr.plants.impulse import Push, velocity_jump
from twr.plants.slope import on_slope, still_tilt, still_torque

PARAMS = twr.preset("paper")
RNG_SEED = 24


def _symbolic_model():
    """The slope's equations of motion and the angular momentum about the contact point, from
    positions and velocities alone (not from the module's formulas)."""
    M, m, I, Ip, l, r, g, al, eps, T = sp.symbols("M m I Ip l r g alpha eps T", real=True)
    t = sp.symbols("t")
    x, th = sp.Function("x")(t), sp.Function("theta")(t)
    e = sp.Matrix([sp.cos(al), sp.sin(al)])  # along the floor
    axle = x * e
    body = axle + l * sp.Matrix([sp.sin(th), sp.cos(th)])  # theta from the vertical
    v_axle, v_body = axle.diff(t), body.diff(t)
    kinetic = (
        m * v_axle.dot(v_axle) / 2
        + I * (x.diff(t) / r) ** 2 / 2
        + M * v_body.dot(v_body) / 2
        + Ip * th.diff(t) ** 2 / 2
    )
    potential = g * (m * axle[1] + M * body[1])
    lag = kinetic - potential
    # generalised forces: T on the wheel (x / r), -eps T on the body
    forces = {x: T / r, th: -eps * T}
    eqs = [sp.diff(lag.diff(q.diff(t)), t) - lag.diff(q) - forces[q] for q in (x, th)]
    xdd, thdd = sp.symbols("xdd thdd")
    xd, thd, xs, ths = sp.symbols("xd thd xs ths")
    subs = {x.diff(t, 2): xdd, th.diff(t, 2): thdd}
    eqs = [sp.expand(e_.subs(subs)) for e_ in eqs]
    subs = {x.diff(t): xd, th.diff(t): thd}
    eqs = [e_.subs(subs).subs({x: xs, th: ths}) for e_ in eqs]
    mass, rhs = sp.linear_eq_to_matrix(eqs, [xdd, thdd])
    # angular momentum (z, counter-clockwise) about the contact point below the axle
    contact = axle - r * sp.Matrix([-sp.sin(al), sp.cos(al)])

    def cross(a, b):
        return a[0] * b[1] - a[1] * b[0]

    momentum = (
        cross(axle - contact, m * v_axle)
        + cross(body - contact, M * v_body)
        - I * x.diff(t) / r  # the wheel turns clockwise as it rolls forward
        - Ip * th.diff(t)  # theta grows clockwise
    )
    momentum = momentum.subs(subs).subs({x: xs, th: ths})
    symbols = (M, m, I, Ip, l, r, g, al, eps, T, xs, xd, ths, thd)
    mass_fn, rhs_fn = sp.lambdify(symbols, mass, "numpy"), sp.lambdify(symbols, rhs, "numpy")

    def accel(*values):
        a = np.array(mass_fn(*values), dtype=float)
        b = np.array(rhs_fn(*values), dtype=float).reshape(2)
        return np.linalg.solve(a, b)

    return accel, sp.lambdify(symbols, momentum, "numpy")


@pytest.fixture(scope="module")
def model():
    return _symbolic_model()


def _numbers(params):
    return params.M, params.m, params.I, params.Ip, params.l, params.r, params.g


@pytest.mark.parametrize("plant", [PAPER, REACTION])
def test_slope_equations_are_the_lagrangian(plant, model):
    accel = model[0]
    rng = np.random.default_rng(RNG_SEED)
    for _ in range(20):
        slope = rng.uniform(-0.7, 0.7)
        th, thd, torque = rng.uniform(-1.2, 1.2), rng.uniform(-3, 3), rng.uniform(-200, 200)
        got = on_slope(plant, slope).accelerations(PARAMS, th, thd, torque)
        want = accel(*_numbers(PARAMS), slope, plant.body_reaction, torque, 0.0, 0.0, th, thd)
        np.testing.assert_allclose(got, want, rtol=EQUIVALENT_FORMULATIONS, atol=1e-9)
    # on a flat floor the symbolic model is the plant's own
    want = accel(*_numbers(PARAMS), 0.0, plant.body_reaction, 50.0, 0.0, 0.0, 0.4, 1.0)
    np.testing.assert_allclose(
        plant.accelerations(PARAMS, 0.4, 1.0, 50.0), want, rtol=EQUIVALENT_FORMULATIONS
    )


@pytest.mark.parametrize("slope_deg", [0.0, 10.0, -15.0])
@pytest.mark.parametrize("height", [None, 0.0, 1.3])
def test_push_balances_angular_momentum_about_the_contact(slope_deg, height, model):
    momentum = model[1]
    slope = math.radians(slope_deg)
    push = Push(impulse=37.0, time=0.0, height=height)
    rng = np.random.default_rng(RNG_SEED)
    for _ in range(10):
        th, xd, thd = rng.uniform(-1.0, 1.0), rng.uniform(-2, 2), rng.uniform(-2, 2)
        dv, dw = velocity_jump(PARAMS, th, push, slope)
        before = momentum(*_numbers(PARAMS), slope, 0.0, 0.0, 0.0, xd, th, thd)
        after = momentum(*_numbers(PARAMS), slope, 0.0, 0.0, 0.0, xd + dv, th, thd + dw)
        h = push.height_on(PARAMS)
        lever = h * math.cos(th) + PARAMS.r * math.cos(slope)  # struck point above contact
        # a forward push at a height turns the robot clockwise: L_z falls by J lever
        assert before - after == pytest.approx(push.impulse * lever, rel=EQUIVALENT_FORMULATIONS)


@pytest.mark.parametrize("plant", [PAPER, REACTION])
@pytest.mark.parametrize("slope_deg", [5.0, -12.0, 30.0])
def test_standing_still_on_a_slope_is_statics(plant, slope_deg):
    slope = math.radians(slope_deg)
    sloped = on_slope(plant, slope)
    weight = (PARAMS.M + PARAMS.m) * PARAMS.g
    torque = still_torque(PARAMS, slope)
    assert torque == pytest.approx(PARAMS.r * weight * math.sin(slope), rel=SAME_FORMULA)
    tilt = still_tilt(PARAMS, slope, plant.body_reaction)
    xdd, thdd = sloped.accelerations(PARAMS, tilt, 0.0, torque)
    assert abs(xdd) < 1e-12 and abs(thdd) < 1e-12
    # the floor holds the weight: friction along it, the normal force into it
    state = np.array([0.0, 0.0, tilt, 0.0])
    f_t, f_n = contact_forces(PARAMS, state, torque, sloped)
    assert f_t == pytest.approx(weight * math.sin(slope), rel=EQUIVALENT_FORMULATIONS)
    assert f_n == pytest.approx(weight * math.cos(slope), rel=EQUIVALENT_FORMULATIONS)
    assert wheel_traction(PARAMS, state, torque, sloped) == pytest.approx(f_t, rel=1e-10)
    assert sloped.holding_torque(PARAMS, tilt) == pytest.approx(torque, rel=1e-10)
    if plant is PAPER:  # the paper's body is not pushed back by the motor: upright
        assert tilt == 0.0


def test_flat_floor_holding_torque_is_the_plants():
    for plant in (PAPER, REACTION):
        tiny = on_slope(plant, 1e-300)  # a slope, but indistinguishable from flat
        assert tiny.holding_torque(PARAMS, 0.3) == pytest.approx(
            plant.holding_torque(PARAMS, 0.3), rel=SAME_FORMULA
        )


def test_rk4_matches_dop853_through_a_push_on_a_slope():
    # the reaction plant (the paper's shares the code path), a law sampled at 100 Hz: the
    # push falls inside a control period, so the reference splits that segment at it
    ctrl = LQRController.lqr(PARAMS, q=(1.0, 100.0, 1.0), r=1e-2, plant="reaction")
    loop = dict(
        params=PARAMS,
        controller=ctrl,
        plant="reaction",
        t_final=0.5,
        dt=1e-3,
        control_period=1e-2,
        slope=math.radians(8.0),
        push=Push(impulse=30.0, time=0.205, height=1.0),
        record_every=5,
    )
    x0 = [0.0, 0.0, 0.05, 0.0]
    rk4 = twr.simulate(initial_state=x0, **loop)
    ref = twr.simulate(initial_state=x0, method="reference", **loop)
    assert rk4.meta["engine"] == "numpy"  # libtwr runs no push
    np.testing.assert_allclose(rk4.state, ref.state, atol=RK4_VS_REFERENCE)
    # the push moved the run: the same loop without it differs
    calm = twr.simulate(initial_state=x0, **{**loop, "push": None})
    assert np.max(np.abs(calm.state[:, 1] - rk4.state[:, 1])) > 0.05
    for key in ("ise_pitch_rad2s", "peak_torque_Nm", "torque_energy_N2m2s"):
        assert rk4.step_metrics[key] == pytest.approx(ref.step_metrics[key], rel=1e-5)


def test_push_at_the_start_is_the_jumped_start():
    ctrl = LQRController.lqr(PARAMS, q=(1.0, 100.0, 1.0), r=1e-2)
    push = Push(impulse=-20.0)
    loop = dict(params=PARAMS, controller=ctrl, t_final=0.05, dt=1e-3, push=push)
    pushed = twr.simulate(initial_state=[0, 0, 0.1, 0], engine="numpy", **loop)
    dv, dw = velocity_jump(PARAMS, 0.1, push)
    start = [0.0, dv, 0.1, dw]
    loop["push"] = None
    plain = twr.simulate(initial_state=start, engine="numpy", **loop)
    np.testing.assert_allclose(pushed.state, plain.state, rtol=0, atol=SAME_FORMULA)


@pytest.mark.parametrize(
    "loop, message",
    [
        (dict(push=Push(5.0, time=0.0015)), "push time must be a multiple of dt"),
        (dict(push=Push(5.0, time=3.0)), "push time must be a multiple of dt"),
        (dict(slope=math.radians(50.0)), "slope must be in [-45, 45] deg"),
        (dict(slope=math.nan), "slope must be a finite number rad"),
        (dict(push=5.0), "push must be a twr.plants.impulse.Push"),
    ],
)
def test_bad_disturbances_are_one_line_errors(loop, message):
    ctrl = LQRController.lqr(PARAMS)
    with pytest.raises(ValueError, match=None) as info:
        twr.simulate(
            initial_state=[0, 0, 0.1, 0],
            params=PARAMS,
            controller=ctrl,
            t_final=1.0,
            dt=1e-3,
            **loop,
        )
    assert message in str(info.value) and "\n" not in str(info.value)


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(impulse=math.inf), "push impulse must be a finite number N s"),
        (dict(impulse=2000.0), "push impulse must be in [-1000, 1000] N s"),
        (dict(impulse=1.0, time=-1.0), "push time must be a finite number >= 0 s"),
        (dict(impulse=1.0, height=-0.1), "push height must be in [0, 10] m"),
    ],
)
def test_bad_push(kwargs, message):
    with pytest.raises(ValueError) as info:
        Push(**kwargs)
    assert message in str(info.value)


def test_c_engine_refuses_a_push_and_a_slope():
    ctrl = LQRController.lqr(PARAMS)
    base = dict(initial_state=[0, 0, 0.1, 0], params=PARAMS, controller=ctrl, t_final=1.0)
    with pytest.raises(ValueError, match="engine='c' runs no push"):
        twr.simulate(engine="c", push=Push(1.0), **base)
    with pytest.raises(ValueError, match="engine='c' implements the plants"):
        twr.simulate(engine="c", slope=0.1, **base)


def test_twr_simulate_push_and_slope(capsys):
    from twr.cli import main

    argv = ["simulate", "--controller", "lqr", "--pitch0", "5", "--t-final", "0.1",
            "--push", "-5@0.05,0.5", "--slope", "3", "--json"]  # fmt: skip
    assert main(argv) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["inputs"]["run"]["push"] == {"impulse": -5.0, "time": 0.05, "height": 0.5}
    assert out["inputs"]["run"]["slope_deg"] == 3.0 and out["engine"] == "numpy"
    with pytest.raises(SystemExit) as exit_:  # the option's own type refuses it
        main(["simulate", "--controller", "lqr", "--pitch0", "5", "--push", "1@-1"])
    err = capsys.readouterr().err
    assert exit_.value.code == 2 and "--push: push time must be a finite number >= 0 s" in err
