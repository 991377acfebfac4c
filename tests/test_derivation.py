"""Symbolic checks of the derivation (docs/errata.md): normalisation, PFL, Lyapunov identities
and the closed-loop characteristic polynomial, then the package's numerical functions against
the symbolic expressions."""

import numpy as np
import pytest
import sympy as sp

from tolerances import EQUIVALENT_FORMULATIONS, FINITE_DIFFERENCE, SAME_FORMULA
from twr import LFBController, LFBGains, preset
from twr.controllers import lfb
from twr.design import lfb_characteristic_polynomial
from twr.plants import model

M, m, I, Ip, l, r, g = sp.symbols("M m I I_p l r g", positive=True)
a, delta, b, k1, kd, kv, kw = sp.symbols("a delta b k_1 k_d k_v k_w", positive=True)
th, thp, qp, qpp, thpp, v, u, qref = sp.symbols("theta theta_p q_p q_pp theta_pp v u q_ref")
s, c = sp.sin(th), sp.cos(th)

# Normalised closed-loop pieces, as written in the derivation.
V0_expr = sp.Rational(1, 2) * (k1 * c**2 - 1) * thp**2 + (1 - c) / (1 + a)
beta_expr = s * (c / (1 + a) - thp**2)
gamma_expr = (1 - k1 * c**2) / (1 + a)
W_expr = (qp - qref) / (1 + a) + k1 * thp * c
W_printed = (qp - qref + k1 * thp * c) / (1 + a)
V1_expr = kd * V0_expr + sp.Rational(1, 2) * kw * W_expr**2
Z_expr = kd * thp * c + kw * W_expr
v_law = -(kv * Z_expr + k1 * beta_expr) / gamma_expr
thpp_pfl = (s - v * c) / (1 + a)  # eq. 8


def d_dtau(expr, v_input=v):
    """Time derivative along q'' = v, theta'' = (sin - v cos)/(1+a) (eqs. 7-8)."""
    return (
        sp.diff(expr, qp) * v_input
        + sp.diff(expr, th) * thp
        + sp.diff(expr, thp) * thpp_pfl.subs(v, v_input)
    )


def test_normalisation_turns_eqs_1_2_into_eqs_3_4():
    # x = l q, t = tau sqrt(l/g):
    # xddot = g q'', thetadot = theta' sqrt(g/l), thetaddot = g/l theta''
    xdd, thd, thdd, T = g * qpp, thp * sp.sqrt(g / l), thpp * g / l, u * M * g * r
    eq1 = M * l * c * xdd + (M * l**2 + Ip) * thdd - M * g * l * s
    eq2 = r * (M + m) * xdd + M * l * r * c * thdd - M * l * r * s * thd**2 + (I / r) * xdd - T
    groups = {Ip: a * M * l**2, m: delta * M, I: b * M * r**2}
    eq3 = c * qpp + (1 + a) * thpp - s
    eq4 = (1 + delta + b) * qpp + c * thpp - s * thp**2 - u
    assert sp.simplify(eq1.subs(groups) / (M * g * l) - eq3) == 0
    assert sp.simplify(eq2.subs(groups) / (M * g * r) - eq4) == 0


def test_pfl_input_makes_q_accelerate_at_v():
    u_pfl = (1 + delta + b - c**2 / (1 + a)) * v + s * c / (1 + a) - thp**2 * s  # eq. 5-6
    solution = sp.solve(
        [c * qpp + (1 + a) * thpp - s, (1 + delta + b) * qpp + c * thpp - s * thp**2 - u_pfl],
        [qpp, thpp],
        dict=True,
    )[0]
    assert sp.simplify(solution[qpp] - v) == 0
    assert sp.simplify(solution[thpp] - thpp_pfl) == 0


def test_printed_eq5_without_the_1_over_1_plus_a_is_wrong():
    u_printed = (1 + delta + b - c**2 / (1 + a)) * v + s * c - thp**2 * s
    qpp_printed = sp.solve(
        [c * qpp + (1 + a) * thpp - s, (1 + delta + b) * qpp + c * thpp - s * thp**2 - u_printed],
        [qpp, thpp],
        dict=True,
    )[0][qpp]
    assert sp.simplify(qpp_printed - v) != 0


def test_dV0_dtau_is_theta_prime_cos_times_k1_beta_plus_v_gamma():
    residual = d_dtau(V0_expr) - thp * c * (k1 * beta_expr + v * gamma_expr)
    assert sp.simplify(sp.expand(residual)) == 0


def test_corrected_W_has_the_derivative_the_proof_needs():
    assert sp.simplify(sp.expand(d_dtau(W_expr) - (k1 * beta_expr + v * gamma_expr))) == 0


def test_printed_W_leaves_a_residual_a_v_over_1_plus_a_squared():
    residual = d_dtau(W_printed) - (k1 * beta_expr + v * gamma_expr) / (1 + a)
    assert sp.simplify(residual - a * v / (1 + a) ** 2) == 0
    assert sp.simplify(residual) != 0


def test_dV1_dtau_under_the_law_is_minus_kv_Z_squared():
    dV1 = d_dtau(V1_expr, v_law)
    assert sp.simplify(sp.expand(sp.together(dV1 + kv * Z_expr**2))) == 0


def _closed_loop_jacobian():
    f = sp.Matrix([v_law, thp, thpp_pfl.subs(v, v_law)])
    x = sp.Matrix([qp, th, thp])
    J = f.jacobian(x).subs({qp: 0, th: 0, thp: 0, qref: 0})
    return sp.simplify(J)


def test_characteristic_polynomial_of_the_derivation():
    s_var = sp.symbols("s")
    J = _closed_loop_jacobian()
    char = sp.expand(sp.simplify(J.charpoly(s_var).as_expr() * (1 + a) * (k1 - 1)))
    expected = (1 + a) * (k1 - 1) * s_var**3 + kv * (1 + a) * (kw * (k1 - 1) + kd) * s_var**2
    expected += s_var + kv * kw
    assert sp.simplify(char - sp.expand(expected)) == 0


# ---------------------------------------------------------------- the package against sympy

PARAMS = preset("paper")
GAINS = LFBGains(k1=40.0, kd=3.0, kv=0.7, kw=0.2)
NUMBERS = {
    a: PARAMS.a,
    delta: PARAMS.delta,
    b: PARAMS.b,
    k1: GAINS.k1,
    kd: GAINS.kd,
    kv: GAINS.kv,
    kw: GAINS.kw,
}


def _random_points(n=25, seed=3):
    rng = np.random.default_rng(seed)
    return (
        rng.uniform(-2, 2, n),
        rng.uniform(-1.2, 1.2, n),
        rng.uniform(-2, 2, n),
        rng.uniform(-1, 1, n),
    )


@pytest.mark.parametrize(
    ("name", "expr", "package"),
    [
        ("V0", V0_expr, lambda q, t, tp, ref: lfb.V0(t, tp, GAINS.k1, PARAMS.a)),
        ("beta", beta_expr, lambda q, t, tp, ref: lfb.beta(t, tp, PARAMS.a)),
        ("gamma", gamma_expr, lambda q, t, tp, ref: lfb.gamma(t, GAINS.k1, PARAMS.a) + 0 * t),
        ("W", W_expr, lambda q, t, tp, ref: lfb.W(q, t, tp, GAINS.k1, PARAMS.a, ref)),
        ("V1", V1_expr, lambda q, t, tp, ref: lfb.V1(q, t, tp, GAINS, PARAMS.a, ref)),
        ("Z", Z_expr, lambda q, t, tp, ref: lfb.Z(q, t, tp, GAINS, PARAMS.a, ref)),
        ("v", v_law, lambda q, t, tp, ref: lfb.law_v(q, t, tp, GAINS, PARAMS.a, ref)),
    ],
)
def test_package_functions_equal_the_symbolic_expressions(name, expr, package):
    f = sp.lambdify((qp, th, thp, qref), expr.subs(NUMBERS), "numpy")
    q, t, tp, ref = _random_points()
    expected = np.broadcast_to(f(q, t, tp, ref), q.shape)
    np.testing.assert_allclose(
        package(q, t, tp, ref), expected, rtol=SAME_FORMULA * 100, atol=SAME_FORMULA, err_msg=name
    )


def test_package_pfl_and_normalised_model_equal_the_symbolic_ones():
    q, t, tp, vv = _random_points(seed=5)
    u_pfl = (1 + delta + b - c**2 / (1 + a)) * v + s * c / (1 + a) - thp**2 * s
    f = sp.lambdify((th, thp, v), u_pfl.subs(NUMBERS), "numpy")
    np.testing.assert_allclose(
        model.pfl_input(PARAMS, t, tp, vv), f(t, tp, vv), rtol=SAME_FORMULA * 100, atol=SAME_FORMULA
    )
    state = np.stack([np.zeros_like(q), q, t, tp], axis=-1)
    deriv = model.normalised_dynamics(PARAMS, state, f(t, tp, vv))
    np.testing.assert_allclose(deriv[:, model.XDOT], vv, atol=EQUIVALENT_FORMULATIONS)
    np.testing.assert_allclose(
        deriv[:, model.THETADOT],
        (np.sin(t) - vv * np.cos(t)) / (1 + PARAMS.a),
        atol=EQUIVALENT_FORMULATIONS,
    )


def test_linearised_lfb_loop_of_the_package_has_the_derivation_polynomial():
    """Finite-difference Jacobian of the package's closed loop (normalised model driven by the
    LFBController's torque) against the roots of the derivation's polynomial."""
    ctrl = LFBController(PARAMS, GAINS)

    def closed_loop(z):  # z = (q', theta, theta')
        state = model.to_physical_state(PARAMS, np.array([0.0, z[0], z[1], z[2]]))
        u = model.to_normalised_input(PARAMS, ctrl(state).torque)
        d = model.normalised_dynamics(PARAMS, np.array([0.0, *z]), u)
        return np.array([d[model.XDOT], d[model.THETA], d[model.THETADOT]])

    h = 1e-6
    J = np.column_stack([(closed_loop(h * e) - closed_loop(-h * e)) / (2 * h) for e in np.eye(3)])
    numeric = np.sort_complex(np.linalg.eigvals(J))
    symbolic = np.sort_complex(np.roots(lfb_characteristic_polynomial(PARAMS, GAINS)))
    np.testing.assert_allclose(numeric, symbolic, rtol=FINITE_DIFFERENCE, atol=FINITE_DIFFERENCE)
