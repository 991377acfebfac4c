"""Each formula entrant's design rule does what it says: the poles where the rule puts them,
the cascade's loops at their stated poles and its anti-windup holding, the sliding surface's
dynamics, the layer's poles and the reaching condition over the stated region, and the
energy-shaping loop's energy identity (sympy), poles and region."""

import math

import numpy as np
import pytest
import scipy.signal
import sympy as sp

from tolerances import (
    EQUIVALENT_FORMULATIONS,
    LINEARISED_POLES,
    PLACED_POLES,
    SAME_FORMULA,
    SHAPED_ENERGY_INCREASE,
)
from twr.controllers.base import ControlStatus
from twr.controllers.energy_shaping import (
    closed_loop_energy,
    design_energy_shaping,
    energy_law_v,
    passive_output,
)
from twr.controllers.linear_model import upright_model
from twr.controllers.lqr import reduced_linearisation
from twr.controllers.mpc_linear import discretise
from twr.controllers.pid_cascade import cascade_step, design_cascade_gains, design_pid_cascade
from twr.controllers.pole_placement import (
    bessel_poles,
    design_pole_placement,
    pole_placement_poles,
)
from twr.controllers.sampled import DEFAULT_CONTROL_PERIOD
from twr.controllers.sliding_mode import design_sliding_mode, reaching_margin
from twr.params import preset
from twr.plants import get_plant
from twr.plants.model import THETA, dynamics
from twr.sim.simulate import simulate

CASES = [(robot, plant) for robot in ("paper", "hobby") for plant in ("paper", "reaction")]


def _sorted(poles):
    return np.sort_complex(np.round(np.asarray(poles, dtype=complex), 9))


def _close_poles(got, want, rel):
    got, want = _sorted(got), _sorted(want)
    scale = np.max(np.abs(want))
    assert np.max(np.abs(got - want)) <= rel * scale, (got, want)


def _linear_gain(law, n_state, include_position, speed_ref=0.0):
    """K of a law that is linear near the upright, T = -K z, read off small unit states."""
    delta = 1e-7
    cols = []
    for j in range(n_state):
        z = np.zeros(n_state)
        z[j] = delta
        state = np.zeros(4)
        keep = [0, 1, 2, 3] if include_position else [1, 2, 3]
        state[keep] = z
        cols.append(-float(law(state, speed_ref).torque) / delta)
    return np.array(cols)


def _loop_jacobian(params, law, plant, h=1e-6):
    J = np.zeros((4, 4))
    for j in range(4):
        d = np.zeros(4)
        d[j] = h
        J[:, j] = (
            dynamics(params, d, law(d).torque, plant) - dynamics(params, -d, law(-d).torque, plant)
        ) / (2 * h)
    return J


# --- pole placement -------------------------------------------------------------------------


@pytest.mark.parametrize("include_position", [True, False])
@pytest.mark.parametrize(("robot", "plant"), CASES)
def test_pole_placement_puts_the_loop_at_the_rule_poles(robot, plant, include_position):
    params = preset(robot)
    law = design_pole_placement(params, plant, include_position=include_position)
    _close_poles(law.closed_loop_eigenvalues(), law.poles, PLACED_POLES)
    # the rule: Bessel of order n whose -3 dB frequency is the unstable pole
    p = upright_model(params, plant).unstable_pole
    n = 4 if include_position else 3
    assert len(law.poles) == n
    gain = np.prod(-law.poles)
    magnitude = abs(gain / np.prod(1j * p - law.poles))
    assert magnitude == pytest.approx(1 / math.sqrt(2), rel=EQUIVALENT_FORMULATIONS)
    # sampled at 200 Hz the loop stays stable (zero-order hold of the law's torque)
    A, B = reduced_linearisation(params, include_position, plant)
    Ad, Bd = discretise(A, B, DEFAULT_CONTROL_PERIOD)
    assert np.max(np.abs(np.linalg.eigvals(Ad - Bd @ law.K.reshape(1, -1)))) < 1.0


def test_pole_placement_ratio_scales_the_poles():
    params = preset("paper")
    base = pole_placement_poles(params, "reaction")
    _close_poles(pole_placement_poles(params, "reaction", ratio=2.0), 2.0 * base, SAME_FORMULA)
    _close_poles(bessel_poles(4, 1.0), scipy.signal.besselap(4, norm="mag")[1], SAME_FORMULA)


# --- the PID cascade ------------------------------------------------------------------------


@pytest.mark.parametrize(("robot", "plant"), CASES)
def test_cascade_loops_sit_at_their_stated_poles(robot, plant):
    params = preset(robot)
    g = design_cascade_gains(params, plant)
    model = upright_model(params, plant)
    a, b = model.a, model.b
    # the pitch subsystem (theta, thetadot, I_th) closed by the I-PD
    inner = np.array([[0.0, 1.0, 0.0], [a - b * g.kp, -b * g.kd, -b * g.ki], [1.0, 0.0, 0.0]])
    w = g.inner_rate
    assert w == pytest.approx(2.0 * model.unstable_pole, rel=SAME_FORMULA)
    np.testing.assert_allclose(np.poly(inner), np.poly([-w, -w, -w]), rtol=1e-9)
    # the speed loop on the slow model xddot = g_eff theta_r
    wv = g.outer_rate
    assert wv == pytest.approx(min(w, model.speed_zero) / 5.0, rel=SAME_FORMULA)
    outer = np.array([[-model.g_eff * g.kpv, -model.g_eff * g.kiv], [1.0, 0.0]])
    np.testing.assert_allclose(np.poly(outer), np.poly([-wv, -wv]), rtol=1e-9)


def _cascade_loop(params, plant, set_point_on_p):
    """The linear cascade on (xdot, theta, thetadot, I_th, I_v), 1/s: the I-PD of the rule or,
    with ``set_point_on_p``, the textbook PID on theta - theta_r."""
    g, m = design_cascade_gains(params, plant), upright_model(params, plant)
    unit = np.eye(5)
    tilt_command = -(g.kpv * unit[0] + g.kiv * unit[4])
    error = unit[1] - tilt_command
    torque = -(g.kp * (error if set_point_on_p else unit[1]) + g.kd * unit[2] + g.ki * unit[3])
    return np.array(
        [m.a_v * unit[1] + m.b_v * torque, unit[2], m.a * unit[1] + m.b * torque, error, unit[0]]
    )


@pytest.mark.parametrize(("robot", "plant"), CASES)
def test_the_textbook_cascade_of_the_rule_is_unstable_and_the_i_pd_is_not(robot, plant):
    params = preset(robot)
    assert np.max(np.linalg.eigvals(_cascade_loop(params, plant, False)).real) < 0.0
    assert np.max(np.linalg.eigvals(_cascade_loop(params, plant, True)).real) > 0.0


def test_slow_model_is_the_holding_acceleration():
    # a tilt held still needs xddot = g tan(theta) on the paper's plant and M g l s / (M l c + k)
    # on the reaction plant (k = r (M+m) + I/r): g_eff is their slope at the upright
    p = preset("paper")
    assert upright_model(p, "paper").g_eff == pytest.approx(p.g, rel=EQUIVALENT_FORMULATIONS)
    k = p.r * (p.M + p.m) + p.I / p.r
    reaction = p.M * p.g * p.l / (p.M * p.l + k)
    assert upright_model(p, "reaction").g_eff == pytest.approx(
        reaction, rel=EQUIVALENT_FORMULATIONS
    )


def test_cascade_integrators_hold_while_their_output_is_clipped():
    params = preset("hobby")
    free = design_cascade_gains(params, "reaction")
    clipped = design_cascade_gains(params, "reaction", torque_limit=0.05)
    state = np.array([0.0, 0.0, 0.05, 0.0])  # leaning: the torque wants about 2 N m
    memory = np.zeros(2)
    torque, after = cascade_step(state, 0.0, memory, clipped)
    assert abs(torque) == pytest.approx(0.05) and after[1] == 0.0  # held
    assert np.all(memory == 0.0)  # the step is pure
    _, after_free = cascade_step(state, 0.0, memory, free)
    assert after_free[1] == pytest.approx(free.period * 0.05)
    # a large speed error clips the tilt command: the speed integrator holds too
    fast = np.array([0.0, 50.0, 0.0, 0.0])
    _, after = cascade_step(fast, 0.0, memory, free)
    assert after[0] == 0.0
    _, after = cascade_step(np.array([0.0, 0.01, 0.0, 0.0]), 0.0, memory, free)
    assert after[0] == pytest.approx(free.period * 0.01)


def test_cascade_memory_starts_again_on_reset():
    law = design_pid_cascade(preset("hobby"), "paper")
    state = np.array([[0.0, 0.1, 0.02, 0.0]])
    first = law(state).torque
    second = law(state).torque
    assert first != second  # the integrators moved
    law.reset()
    assert law(state).torque == first
    assert law(np.zeros((3, 4))).torque.shape == (3,)  # a new batch is a new run


# --- sliding mode ---------------------------------------------------------------------------


@pytest.mark.parametrize(("robot", "plant"), CASES)
def test_sliding_surface_and_layer_have_the_rule_poles(robot, plant):
    params = preset(robot)
    law = design_sliding_mode(params, plant)
    g = law.gains
    model = upright_model(params, plant)
    lam = g.sliding_rate
    assert lam == pytest.approx(model.unstable_pole, rel=SAME_FORMULA)
    sliding = np.array([[0.0, model.g_eff], [-g.c0, -g.c1]])  # (w, theta) on s = 0
    np.testing.assert_allclose(np.poly(sliding), np.poly([-lam, -lam]), rtol=1e-9)
    # inside the layer the law is linear: the loop has -lambda_s twice and -lambda_bl
    A, B = reduced_linearisation(params, False, plant)
    K = _linear_gain(law, 3, include_position=False)
    want = np.poly([-lam, -lam, -g.layer_rate])
    np.testing.assert_allclose(np.poly(A - B @ K.reshape(1, -1)), want, rtol=1e-6)
    assert g.phi == pytest.approx(g.K / g.layer_rate, rel=SAME_FORMULA)


@pytest.mark.parametrize(("robot", "plant"), CASES)
def test_sliding_gain_covers_the_model_error_over_the_region(robot, plant):
    params = preset(robot)
    g = design_sliding_mode(params, plant).gains
    rng = np.random.default_rng(7)
    theta = rng.uniform(-g.tilt_bound, g.tilt_bound, 4000)
    rate = rng.uniform(-g.rate_bound, g.rate_bound, 4000)
    # outside the layer s s' < 0 for either sign of s, off the design grid too
    assert np.min(reaching_margin(params, plant, g, theta, rate)) > 0.0
    # and the bound is needed: half the gain fails somewhere in the region
    half = type(g)(**{**g.__dict__, "K": 0.5 * g.K})
    assert np.min(reaching_margin(params, plant, half, theta, rate)) < 0.0


# --- energy shaping -------------------------------------------------------------------------


def _shaped_loop():
    """The closed loop of the module docstring in the field of rational functions over Q of
    the state, the constants and S = sin theta, C = cos theta (independent: the identity below
    needs no S^2 + C^2 = 1): (the field's generators, E, y, v, theta'')."""
    names = "theta thetap q e a kappa lambda eps kd rho e_ S C"
    gens = sp.field(names, sp.QQ)[1:]
    th, thp, q, e, a, kap, lam, eps, kd, rho, ee, s, c = gens
    n, D = c + rho * ee, 1 + a + rho * c
    mb = kap * n - rho
    ma = mb**2 + lam * (D - n * mb)
    h = (kap - lam) * (s + rho * ee * th) - rho * th
    energy = (ma * thp**2 + 2 * mb * thp * e + e**2) / 2 + lam * (c - 1) + eps / 2 * (q + h) ** 2
    y = (ma * thp + mb * e) * (-n / D) + mb * thp + e
    v0 = -(mb * s * (1 + rho * thp**2) / D + _d_theta(mb, th, s, c) * thp**2 + eps * (q + h))
    v = v0 * D / (D - n * mb) - kd * y
    thpp = (s * (1 + rho * thp**2) - n * v) / D  # either plant's pitch under q'' = v
    return gens, energy, y, v, thpp


def _d_theta(f, th, s, c):
    """d f / d theta with S = sin theta and C = cos theta."""
    return f.diff(th) + f.diff(s) * c - f.diff(c) * s


def test_energy_identity_holds_symbolically_and_in_the_code():
    gens, energy, y, v, thpp = _shaped_loop()
    th, thp, q, e, a, kap, lam, eps, kd, rho, ee, s, c = gens
    rate = _d_theta(energy, th, s, c) * thp + energy.diff(thp) * thpp
    rate += energy.diff(q) * e + energy.diff(e) * v
    assert rate + kd * y**2 == 0  # dE/dtau = -kd y^2, exactly
    # the pitch equation is the plants' own (eq. 8 at rho = 0, the reaction plant's PFL) and
    # the module's functions are these expressions, for the designs of both plants
    names = sp.symbols("theta thetap q e a kappa lambda eps kd rho e_ S C")
    functions = {
        key: sp.lambdify(names, element.as_expr(), "numpy")
        for key, element in (("E", energy), ("y", y), ("v", v), ("thpp", thpp))
    }
    params = preset("hobby")
    rng = np.random.default_rng(3)
    q_, e_, th_, thp_ = rng.uniform(-0.2, 0.2, (4, 20))
    for plant in ("paper", "reaction"):
        g = design_energy_shaping(params, plant).gains
        at = (th_, thp_, q_, e_, g.a, g.kappa, g.lam, g.eps, g.kd, g.rho, g.e)
        at += (np.sin(th_), np.cos(th_))
        v_num = energy_law_v(q_, e_, th_, thp_, g)
        _, want = get_plant(plant).pfl_accelerations(params, th_, thp_, v_num)
        same = dict(rtol=EQUIVALENT_FORMULATIONS)
        np.testing.assert_allclose(functions["thpp"](*at), want, **same)
        np.testing.assert_allclose(v_num, functions["v"](*at), **same)
        np.testing.assert_allclose(
            closed_loop_energy(q_, e_, th_, thp_, g), functions["E"](*at), **same
        )
        np.testing.assert_allclose(passive_output(e_, th_, thp_, g), functions["y"](*at), **same)


@pytest.mark.parametrize("include_position", [True, False])
@pytest.mark.parametrize(("robot", "plant"), CASES)
def test_energy_shaping_linear_loop_is_the_pole_placement_one(robot, plant, include_position):
    params = preset(robot)
    law = design_energy_shaping(params, plant, include_position=include_position)
    J = _loop_jacobian(params, law, plant)
    if not include_position:
        J = J[1:, 1:]  # x does not enter the law
    want = pole_placement_poles(params, plant, include_position=include_position)
    _close_poles(np.linalg.eigvals(J), want, LINEARISED_POLES)


@pytest.mark.parametrize("plant", ["paper", "reaction"])
def test_energy_shaping_region_and_guard(plant):
    params = preset("paper")
    law = design_energy_shaping(params, plant)
    g = law.gains
    tilt = g.theta_tilde
    assert tilt < math.pi / 2 and abs(g.shaping_margin(tilt)) < 1e-12
    assert np.all(g.shaping_margin(np.linspace(-0.999, 0.999, 101) * tilt) < 0)
    if plant == "paper":  # rho = 0: arccos(sqrt((1+a)/kappa))
        assert math.cos(tilt) ** 2 * g.kappa == pytest.approx(1 + g.a, rel=SAME_FORMULA)
    assert law([0.0, 0.0, tilt, 0.0]).status == ControlStatus.SINGULAR
    assert law([0.0, 0.0, 0.9 * tilt, 0.0]).status == ControlStatus.OK
    with pytest.raises(ValueError, match="speed_ref = 0"):
        law([0.0, 0.0, 0.0, 0.0], 0.5)
    # the certified level is the least energy on the region's edge
    rng = np.random.default_rng(5)
    edge = closed_loop_energy(
        rng.uniform(-1, 1, 5000), rng.uniform(-1, 1, 5000), tilt, rng.uniform(-1, 1, 5000), g
    )
    assert np.min(edge) >= g.certified_level
    best_q = -((g.kappa - g.lam) * (math.sin(tilt) + g.rho * g.e * tilt) - g.rho * tilt)
    assert closed_loop_energy(best_q, 0.0, tilt, 0.0, g) == pytest.approx(g.certified_level)
    rest = g.certified_rest_tilt()
    assert closed_loop_energy(0.0, 0.0, rest, 0.0, g) == pytest.approx(g.certified_level)


def test_shaped_energy_does_not_rise_along_the_continuous_loop():
    params = preset("hobby")
    law = design_energy_shaping(params, "reaction")
    traj = simulate(
        params=params, controller=law, plant="reaction", initial_state=[0.02, 0.0, 0.1, 0.0],
        t_final=0.5, dt=1e-3, engine="numpy",
    )  # fmt: skip
    energy = traj.lyapunov
    assert traj.status == 0 and energy[-1] < 0.05 * energy[0]
    assert np.max(np.diff(energy)) <= SHAPED_ENERGY_INCREASE * energy[0]
    assert np.max(np.abs(traj.state[:, THETA])) < law.gains.theta_tilde  # inside the region
