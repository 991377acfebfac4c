"""The LFB law re-derived for the reaction plant (docs/reaction-plant.md): every identity
symbolically, the package's functions against the symbolic expressions, and the Lyapunov
identities numerically along DOP853 trajectories of the dimensional reaction plant."""

import math

import numpy as np
import pytest
import sympy as sp
from scipy.integrate import cumulative_trapezoid, solve_ivp

from tolerances import (
    FINITE_DIFFERENCE,
    SAME_FORMULA,
    V1_IDENTITY,
    V1_INCREASE,
)
from twr import LFBGains, preset
from twr.controllers import lfb_reaction as L
from twr.plants import model

a, delta, b, rho, k1, kd, kv, kw = sp.symbols("a delta b rho k_1 k_d k_v k_w", positive=True)
th, thp, qp, qpp, thpp, v, u, qref = sp.symbols("theta theta_p q_p q_pp theta_pp v u q_ref")
s, c = sp.sin(th), sp.cos(th)
e = 1 + delta + b
D = 1 + a + rho * c
n = c + rho * e

# The construction of docs/reaction-plant.md.
u_pfl = (((1 + a) * e - c**2) * v + s * c - (1 + a) * s * thp**2) / D
thpp_pfl = (s * (1 + rho * thp**2) - n * v) / D
P_expr = k1 * n**2 - (1 + a + 2 * rho * c + rho**2 * e) / (1 + a)
V0_expr = P_expr * thp**2 / 2 + (1 - c) / (1 + a)
mu_expr = k1 * n - rho / (1 + a)
W_expr = (qp - qref) / (1 + a) + mu_expr * thp
gamma_expr = -P_expr / D
drift_expr = -k1 * s * thp**2 + mu_expr * s * (1 + rho * thp**2) / D
V1_expr = kd * V0_expr + kw * W_expr**2 / 2
Z_expr = kd * n * thp + kw * W_expr
v_law = -(kv * Z_expr + drift_expr) / gamma_expr


def d_dtau(expr, v_input=v):
    """Time derivative along q'' = v and the reaction plant's theta'' under the PFL."""
    return (
        sp.diff(expr, qp) * v_input
        + sp.diff(expr, th) * thp
        + sp.diff(expr, thp) * thpp_pfl.subs(v, v_input)
    )


def _zero(expr):
    """Exact zero test: cancel the rational function, then let simplify apply trig identities
    (cancel alone is fast; expanding the law's derivative first is not)."""
    reduced = sp.cancel(sp.together(expr))
    return reduced == 0 or sp.simplify(reduced) == 0


def test_pfl_makes_q_double_prime_v_and_gives_the_pitch_equation():
    eq3r = c * qpp + (1 + a) * thpp - s + rho * u_pfl
    eq4 = e * qpp + c * thpp - s * thp**2 - u_pfl
    sol = sp.solve([eq3r, eq4], [qpp, thpp], dict=True)[0]
    assert _zero(sol[qpp] - v)
    assert _zero(sol[thpp] - thpp_pfl)


def test_dW_dtau_is_gamma_v_plus_drift_and_gamma_is_minus_P_over_D():
    assert _zero(d_dtau(W_expr) - (gamma_expr * v + drift_expr))


def test_dV0_dtau_is_n_theta_prime_times_dW_dtau():
    assert _zero(d_dtau(V0_expr) - n * thp * (gamma_expr * v + drift_expr))


def test_dV1_dtau_under_the_law_is_minus_kv_Z_squared():
    assert _zero(d_dtau(V1_expr, v_law) + kv * Z_expr**2)


def test_at_rho_zero_every_piece_is_the_paper_law():
    paper = {
        P_expr: k1 * c**2 - 1,
        V0_expr: sp.Rational(1, 2) * (k1 * c**2 - 1) * thp**2 + (1 - c) / (1 + a),
        W_expr: (qp - qref) / (1 + a) + k1 * thp * c,
        gamma_expr: (1 - k1 * c**2) / (1 + a),
        drift_expr: k1 * s * (c / (1 + a) - thp**2),
        Z_expr: kd * thp * c + kw * ((qp - qref) / (1 + a) + k1 * thp * c),
        thpp_pfl: (s - v * c) / (1 + a),
        u_pfl: (1 + delta + b - c**2 / (1 + a)) * v + s * c / (1 + a) - thp**2 * s,
    }
    for ours, theirs in paper.items():
        assert _zero(ours.subs(rho, 0) - theirs)


def test_characteristic_polynomial_of_the_linearised_loop():
    f = sp.Matrix([v_law, thp, thpp_pfl.subs(v, v_law)])
    x = sp.Matrix([qp, th, thp])
    J = f.jacobian(x).subs({qp: 0, th: 0, thp: 0, qref: 0})
    s_var = sp.symbols("s")
    p0 = (1 + a) * P_expr.subs(th, 0)
    n0 = 1 + rho * e
    expected = p0 * s_var**3 + kv * (kw * p0 + kd * (1 + a) * n0**2) * s_var**2 + s_var + kv * kw
    assert _zero(J.charpoly(s_var).as_expr() * p0 - expected)


# ------------------------------------------------------------ the package against sympy

PARAMS = preset("paper")
GAINS = LFBGains(k1=1.6, kd=0.9, kv=0.7, kw=0.2)
NUMBERS = {
    a: PARAMS.a,
    delta: PARAMS.delta,
    b: PARAMS.b,
    rho: PARAMS.r / PARAMS.l,
    k1: GAINS.k1,
    kd: GAINS.kd,
    kv: GAINS.kv,
    kw: GAINS.kw,
}


def _points(n=25, seed=4):
    rng = np.random.default_rng(seed)
    return rng.uniform(-2, 2, n), rng.uniform(-1.4, 1.4, n), rng.uniform(-2, 2, n), 0.3


@pytest.mark.parametrize(
    ("name", "expr", "package"),
    [
        ("P", P_expr, lambda q, t, tp, r: L.kinetic_coefficient(t, GAINS.k1, PARAMS)),
        ("V0", V0_expr, lambda q, t, tp, r: L.V0(t, tp, GAINS.k1, PARAMS)),
        ("W", W_expr, lambda q, t, tp, r: L.W(q, t, tp, GAINS.k1, PARAMS, r)),
        ("gamma", gamma_expr, lambda q, t, tp, r: L.gamma(t, GAINS.k1, PARAMS)),
        ("drift", drift_expr, lambda q, t, tp, r: L.drift(t, tp, GAINS.k1, PARAMS)),
        ("V1", V1_expr, lambda q, t, tp, r: L.V1(q, t, tp, GAINS, PARAMS, r)),
        ("Z", Z_expr, lambda q, t, tp, r: L.Z(q, t, tp, GAINS, PARAMS, r)),
        ("v", v_law, lambda q, t, tp, r: L.law_v(q, t, tp, GAINS, PARAMS, r)),
    ],
)
def test_package_functions_equal_the_symbolic_expressions(name, expr, package):
    f = sp.lambdify((qp, th, thp, qref), expr.subs(NUMBERS), "numpy")
    q, t, tp, ref = _points()
    expected = np.broadcast_to(f(q, t, tp, ref), q.shape)
    np.testing.assert_allclose(
        package(q, t, tp, ref), expected, rtol=SAME_FORMULA * 100, atol=SAME_FORMULA, err_msg=name
    )


def test_theta_tilde_is_where_P_vanishes_and_k1_for_it_inverts_it():
    for deg in (80.0, 86.0, 89.0, 100.0):
        k = L.k1_for_theta_tilde(math.radians(deg), PARAMS)
        assert math.degrees(L.theta_tilde(k, PARAMS)) == pytest.approx(deg, rel=1e-10)
        assert abs(L.kinetic_coefficient(math.radians(deg), k, PARAMS)) < SAME_FORMULA
        inside = np.radians(np.linspace(-deg + 0.01, deg - 0.01, 101))
        assert np.all(L.kinetic_coefficient(inside, k, PARAMS) > 0)
    assert L.certified_tilt(L.k1_for_theta_tilde(math.radians(100), PARAMS), PARAMS) == L.FALL_ANGLE


def test_k1_for_a_too_small_tilt_names_the_range():
    """Below about 2 degrees P(0) falls within the singularity guard (k1 near k1_min)."""
    with pytest.raises(ValueError, match=r"theta_tilde of the reaction plant must be in \(2\.13"):
        L.k1_for_theta_tilde(math.radians(2.0), PARAMS)
    assert L.k1_for_theta_tilde(math.radians(30.0), PARAMS) < 1.0  # k1 > 1 is not required


def test_design_puts_the_polynomial_at_a_triple_pole():
    gains = L.design_lfb_reaction(PARAMS, math.radians(86.0))
    sigma = L.slowest_rate_bound(PARAMS, gains.k1) * PARAMS.time_scale
    coeffs = L.characteristic_polynomial(PARAMS, gains)
    np.testing.assert_allclose(coeffs / coeffs[0], np.poly([-sigma] * 3), rtol=SAME_FORMULA * 100)


def test_package_closed_loop_linearisation_has_the_symbolic_polynomial():
    """Central differences of the package's loop (reaction plant under the controller's
    torque) against the characteristic polynomial of the derivation, coefficient by
    coefficient (a triple pole itself is ill-conditioned; its polynomial is not)."""
    ctrl = L.LFBReactionController(PARAMS, GAINS)

    def closed_loop(z):
        state = model.to_physical_state(PARAMS, np.array([0.0, *z]))
        u_ = model.to_normalised_input(PARAMS, ctrl(state).torque)
        return model.normalised_dynamics(PARAMS, np.array([0.0, *z]), u_, plant="reaction")[1:]

    h = 1e-6
    J = np.column_stack(
        [(closed_loop(h * e_) - closed_loop(-h * e_)) / (2 * h) for e_ in np.eye(3)]
    )
    coeffs = L.characteristic_polynomial(PARAMS, GAINS)
    np.testing.assert_allclose(
        np.poly(J), coeffs / coeffs[0], rtol=FINITE_DIFFERENCE, atol=FINITE_DIFFERENCE
    )


# ------------------------------------------------------------ along trajectories (DOP853)

DESIGNED = L.design_lfb_reaction(PARAMS, math.radians(89.0))


def _run(ctrl, state0, t_final, speed_ref=0.0):
    def rhs(_t, x):
        return model.dynamics(PARAMS, x, float(ctrl(x, speed_ref).torque), "reaction")

    # tight tolerances, read out on a 1 ms grid (the quadrature grid of V1_IDENTITY)
    grid = np.linspace(0.0, t_final, int(round(t_final / 1e-3)) + 1)
    sol = solve_ivp(
        rhs, (0.0, t_final), state0, method="DOP853", rtol=1e-10, atol=1e-12, t_eval=grid
    )
    assert sol.status == 0, sol.message
    return sol


@pytest.mark.parametrize("gains", [DESIGNED, GAINS], ids=["designed", "generic"])
@pytest.mark.parametrize(
    "state0",
    [[0.0, 0.0, math.radians(85.0), 0.0], [0.0, 0.3, math.radians(-30.0), 0.5]],
    ids=["85deg", "-30deg"],
)
@pytest.mark.parametrize("speed_ref", [0.0, 0.5])
def test_V1_never_increases_and_its_identity_holds(gains, state0, speed_ref):
    ctrl = L.LFBReactionController(PARAMS, gains)
    sol = _run(ctrl, state0, 4.0, speed_ref)
    states = sol.y.T
    v1 = ctrl.lyapunov(states, speed_ref)
    assert np.max(np.diff(v1)) < V1_INCREASE
    assert v1[-1] < 0.2 * v1[0]
    qp_ = states[:, 1] / PARAMS.speed_scale
    thp_ = states[:, 3] * PARAMS.time_scale
    z = L.Z(qp_, states[:, 2], thp_, gains, PARAMS, speed_ref / PARAMS.speed_scale)
    dissipated = cumulative_trapezoid(gains.kv * z**2, sol.t / PARAMS.time_scale, initial=0.0)
    assert np.max(np.abs(v1 - v1[0] + dissipated)) < V1_IDENTITY * max(1.0, v1[0])


def test_every_start_from_rest_below_the_certified_tilt_is_certified_and_recovers():
    ctrl = L.LFBReactionController(PARAMS, DESIGNED)
    for deg in (20.0, 60.0, 88.0):
        state0 = [0.0, 0.0, math.radians(deg), 0.0]
        assert ctrl.in_region(state0)
        final = _run(ctrl, state0, 8.0).y[:, -1]
        assert abs(final[2]) < math.radians(0.5) and abs(final[1]) < 0.05
    assert not ctrl.in_region([0.0, 0.0, math.radians(89.5), 0.0])


def test_the_paper_law_on_the_reaction_plant_loses_its_identity():
    """The paper's law applied to the reaction plant: its V1 rises (the certificate is void)."""
    from twr.controllers.lfb import LFBController
    from twr.design import design_lfb

    paper_ctrl = LFBController(PARAMS, design_lfb(PARAMS, math.radians(40.0)))

    v1 = paper_ctrl.lyapunov(_run(paper_ctrl, [0.0, 0.0, math.radians(20.0), 0.0], 1.0).y.T)
    assert np.max(np.diff(v1)) > 1e3 * V1_INCREASE


def test_singular_guard_and_nonfinite_states():
    k = L.k1_for_theta_tilde(math.radians(85.0), PARAMS)
    ctrl = L.LFBReactionController(PARAMS, LFBGains(k1=k, kd=1.0, kv=1.0, kw=0.1))
    out = ctrl(np.array([[0.0, 0.0, math.radians(85.0), 0.0], [np.nan, 0.0, 0.1, 0.0]]))
    assert list(out.status) == [1, 2] and list(out.torque) == [0.0, 0.0]
    assert ctrl.singularity_margin([0.0, 0.0, math.radians(85.0), 0.0]) < 0
    with pytest.raises(ValueError, match="singular_guard"):
        L.LFBReactionController(PARAMS, DESIGNED, singular_guard=-1.0)
