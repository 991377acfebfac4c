"""The reaction plant derived by Lagrange's method with sympy, its reduction to the paper's
eqs. 1-2 without the reaction, its normalisation (one extra group r/l), and the package's
functions against the derivation at random states."""

import numpy as np
import pytest
import sympy as sp

from tolerances import EQUIVALENT_FORMULATIONS, FINITE_DIFFERENCE
from twr import preset
from twr.plants import model, reaction

M, m, I, Ip, l, r, g = sp.symbols("M m I I_p l r g", positive=True)
t = sp.symbols("t")
T = sp.symbols("T")
xf, thf = sp.Function("x")(t), sp.Function("theta")(t)
X, XD, XDD, TH, THD, THDD = sp.symbols("x xd xdd th thd thdd")


def _lagrange_equations(reaction_on: bool):
    """Euler-Lagrange equations in (x, theta) with the motor torque T as a generalised force.

    The wheels roll without slip (wheel angle phi = x/r); the motor acts on the relative
    wheel-body angle phi - theta, so its virtual work is T (dx/r - dtheta). Without the
    reaction (the paper's plant) it is T dx/r.
    """
    xd, thd = sp.diff(xf, t), sp.diff(thf, t)
    body_vx = xd + l * sp.cos(thf) * thd
    body_vz = -l * sp.sin(thf) * thd
    kinetic = (
        sp.Rational(1, 2) * m * xd**2
        + sp.Rational(1, 2) * I * (xd / r) ** 2
        + sp.Rational(1, 2) * M * (body_vx**2 + body_vz**2)
        + sp.Rational(1, 2) * Ip * thd**2
    )
    lagrangian = kinetic - M * g * l * sp.cos(thf)
    q_x, q_th = T / r, (-T if reaction_on else 0)
    eqs = []
    for coord, force in ((xf, q_x), (thf, q_th)):
        el = sp.diff(sp.diff(lagrangian, sp.diff(coord, t)), t) - sp.diff(lagrangian, coord)
        eqs.append(el - force)
    subs = {
        sp.diff(xf, t, 2): XDD,
        sp.diff(thf, t, 2): THDD,
        sp.diff(xf, t): XD,
        sp.diff(thf, t): THD,
        xf: X,
        thf: TH,
    }
    return [sp.expand(e.subs(subs)) for e in eqs]


C, S = sp.cos(TH), sp.sin(TH)
EQ1 = M * l * C * XDD + (M * l**2 + Ip) * THDD - M * g * l * S
EQ2 = r * (M + m) * XDD + M * l * r * C * THDD - M * l * r * S * THD**2 + (I / r) * XDD - T


def test_lagrange_without_the_reaction_gives_eqs_1_2():
    ex, eth = _lagrange_equations(reaction_on=False)
    assert sp.simplify(eth - EQ1) == 0
    assert sp.simplify(r * ex - EQ2) == 0


def test_lagrange_with_the_reaction_adds_minus_T_to_eq_1_only():
    ex, eth = _lagrange_equations(reaction_on=True)
    assert sp.simplify(eth - (EQ1 + T)) == 0  # M l c xdd + (M l^2 + Ip) thdd - M g l s = -T
    assert sp.simplify(r * ex - EQ2) == 0


def test_normalisation_gains_the_group_r_over_l():
    a, delta, b, u, rho = sp.symbols("a delta b u rho", positive=True)
    qpp, thp, thpp = sp.symbols("q_pp theta_p theta_pp")
    _, eth = _lagrange_equations(reaction_on=True)
    subs = {XDD: g * qpp, THD: thp * sp.sqrt(g / l), THDD: thpp * g / l, T: u * M * g * r}
    groups = {Ip: a * M * l**2, m: delta * M, I: b * M * r**2}
    eq3r = sp.simplify(eth.subs(subs).subs(groups) / (M * g * l))
    expected = C * qpp + (1 + a) * thpp - S + (r / l) * u
    assert sp.simplify(eq3r - expected) == 0
    # the only new group is rho = r/l
    assert sp.simplify(eq3r.subs(r, rho * l) - expected.subs(r, rho * l)) == 0
    assert eq3r.free_symbols - {TH, qpp, thpp, a, u} == {r, l}


PARAMS = preset("paper")


def _random_states(n=40, seed=11):
    rng = np.random.default_rng(seed)
    th = rng.uniform(-1.5, 1.5, n)
    thd = rng.uniform(-5.0, 5.0, n)
    torque = rng.uniform(-200.0, 200.0, n)
    xd = rng.uniform(-3.0, 3.0, n)
    return xd, th, thd, torque


def test_package_accelerations_solve_the_lagrange_equations():
    ex, eth = _lagrange_equations(reaction_on=True)
    numbers = {M: PARAMS.M, m: PARAMS.m, I: PARAMS.I, Ip: PARAMS.Ip, l: PARAMS.l, r: PARAMS.r}
    numbers[g] = PARAMS.g
    f_x = sp.lambdify((TH, THD, XDD, THDD, T), ex.subs(numbers), "numpy")
    f_th = sp.lambdify((TH, THD, XDD, THDD, T), eth.subs(numbers), "numpy")
    _, th, thd, torque = _random_states()
    xdd, thdd = reaction.accelerations(PARAMS, th, thd, torque)
    scale = PARAMS.M * PARAMS.g * PARAMS.l + np.abs(torque)
    np.testing.assert_allclose(
        f_x(th, thd, xdd, thdd, torque) / scale, 0, atol=EQUIVALENT_FORMULATIONS
    )
    np.testing.assert_allclose(
        f_th(th, thd, xdd, thdd, torque) / scale, 0, atol=EQUIVALENT_FORMULATIONS
    )


def test_zero_torque_is_the_paper_plant():
    _, th, thd, _ = _random_states()
    for ours, paper in zip(
        reaction.accelerations(PARAMS, th, thd, 0.0),
        model.accelerations(PARAMS, th, thd, 0.0),
        strict=True,
    ):
        np.testing.assert_allclose(ours, paper, rtol=EQUIVALENT_FORMULATIONS)


def test_dimensional_and_normalised_reaction_models_agree():
    xd, th, thd, torque = _random_states(seed=12)
    state = np.stack([np.zeros_like(th), xd, th, thd], axis=-1)
    phys = model.dynamics(PARAMS, state, torque, plant="reaction")
    nstate = model.to_normalised_state(PARAMS, state)
    nder = model.normalised_dynamics(
        PARAMS, nstate, model.to_normalised_input(PARAMS, torque), plant="reaction"
    )
    # d/dt = sqrt(g/l) d/dtau and the state scales of model.to_physical_state
    from_norm = model.to_physical_state(PARAMS, nder) / PARAMS.time_scale
    np.testing.assert_allclose(
        phys, from_norm, rtol=EQUIVALENT_FORMULATIONS, atol=EQUIVALENT_FORMULATIONS
    )


def test_pfl_input_gives_q_double_prime_v_and_the_stated_pitch_acceleration():
    _, th, thd, _ = _random_states(seed=13)
    thp = thd * PARAMS.time_scale
    v = np.random.default_rng(2).uniform(-2, 2, th.size)
    u = reaction.pfl_input(PARAMS, th, thp, v)
    nstate = np.stack([np.zeros_like(th), np.zeros_like(th), th, thp], axis=-1)
    d = model.normalised_dynamics(PARAMS, nstate, u, plant="reaction")
    _, thpp = reaction.pfl_accelerations(PARAMS, th, thp, v)
    np.testing.assert_allclose(d[:, model.XDOT], v, atol=EQUIVALENT_FORMULATIONS)
    np.testing.assert_allclose(d[:, model.THETADOT], thpp, atol=EQUIVALENT_FORMULATIONS)


def test_energy_changes_at_the_motor_power_relative_to_the_body():
    """dE/dt = T (xdot/r - thetadot) on the reaction plant (the paper's plant: T xdot/r)."""
    xd, th, thd, torque = _random_states(seed=14)
    state = np.stack([np.zeros_like(th), xd, th, thd], axis=-1)
    f = model.dynamics(PARAMS, state, torque, plant="reaction")
    h = 1e-6
    rate = (model.energy(PARAMS, state + h * f) - model.energy(PARAMS, state - h * f)) / (2 * h)
    power = model.power(PARAMS, state, torque, "reaction")
    np.testing.assert_allclose(
        rate, power, rtol=FINITE_DIFFERENCE, atol=FINITE_DIFFERENCE * PARAMS.torque_scale
    )


def test_linearisation_matches_finite_differences():
    A, B = model.linearise(PARAMS, "reaction")
    h = 1e-6
    J = np.column_stack(
        [
            (
                model.dynamics(PARAMS, h * e, 0.0, plant="reaction")
                - model.dynamics(PARAMS, -h * e, 0.0, plant="reaction")
            )
            / (2 * h)
            for e in np.eye(4)
        ]
    )
    JB = model.dynamics(PARAMS, np.zeros(4), h, plant="reaction") - model.dynamics(
        PARAMS, np.zeros(4), -h, plant="reaction"
    )
    np.testing.assert_allclose(A, J, rtol=FINITE_DIFFERENCE, atol=FINITE_DIFFERENCE)
    np.testing.assert_allclose(
        B[:, 0], JB / (2 * h), rtol=FINITE_DIFFERENCE, atol=FINITE_DIFFERENCE
    )


@pytest.mark.parametrize("deg", [10.0, 45.0, 80.0])
def test_holding_torque_holds_the_body_still(deg):
    th = np.radians(deg)
    _, thdd = reaction.accelerations(PARAMS, th, 0.0, reaction.holding_torque(PARAMS, th))
    assert abs(thdd) < EQUIVALENT_FORMULATIONS
