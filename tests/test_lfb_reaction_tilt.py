"""The reaction law's design rule for every robot (docs/reaction-plant.md, section 5): the
bound on k1 is P(0) > 0, not the paper's k1 > 1; on (k1_min, inf) the singularity grows
strictly from the upright, so every requested tilt has one k1. Symbolically where it is an
identity, numerically along DOP853 trajectories of the hobby robot (r/l = 0.51, whose
singularity is past 96 degrees for every k1 > 1)."""

import math

import numpy as np
import pytest
import sympy as sp
from scipy.integrate import cumulative_trapezoid, solve_ivp

from test_lfb_reaction import D, P_expr, _zero, a, c, e, k1, n, rho, s, th
from tolerances import SAME_FORMULA, V1_IDENTITY, V1_INCREASE
from twr import preset
from twr.controllers import lfb_reaction as L
from twr.design import lfb_gains
from twr.plants import model

HOBBY = preset("hobby")
BRACKET = 1 + a + 2 * rho * c + rho**2 * e  # the kinetic quadratic form [rho, 1] M [rho, 1]^T
KAPPA = BRACKET / ((1 + a) * n**2)  # P = 0 solved for k1


def test_P_at_the_upright_is_k1_above_k1_min_times_a_square():
    k1_min = BRACKET.subs(th, 0) / ((1 + a) * (1 + rho * e) ** 2)
    assert _zero(P_expr.subs(th, 0) - (k1 - k1_min) * (1 + rho * e) ** 2)


def test_k1_min_is_below_one_for_every_positive_rho():
    """(1+a)(1 + rho e)^2 - bracket(0) = rho ((1+a) e - 1)(2 + rho e), positive since e > 1."""
    gap = (1 + a) * (1 + rho * e) ** 2 - BRACKET.subs(th, 0)
    assert sp.expand(gap - rho * ((1 + a) * e - 1) * (2 + rho * e)) == 0
    for params in (preset("paper"), HOBBY):
        assert 0.0 < L.k1_lower_bound(params) < 1.0


def test_kappa_grows_with_the_tilt_while_n_is_positive():
    """d kappa/d theta = 2 s D/((1+a) n^3): with D, n > 0 below 90 degrees the map tilt -> k1
    is strictly increasing, so each tilt has one k1."""
    assert _zero(sp.diff(KAPPA, th) - 2 * s * D / ((1 + a) * n**3))
    assert _zero(P_expr.subs(k1, KAPPA))


@pytest.mark.parametrize("name", ["paper", "hobby"])
def test_theta_tilde_runs_from_the_upright_and_inverts_k1_for_theta_tilde(name):
    params = preset(name)
    k_min = L.k1_lower_bound(params)
    assert L.theta_tilde(k_min * (1 - 1e-9), params) == 0.0
    ks = k_min + np.geomspace(1e-6, 50.0, 400)
    tilts = np.array([L.theta_tilde(k, params) for k in ks])
    assert tilts[0] < math.radians(0.5) and np.all(np.diff(tilts) >= 0)
    assert np.all(np.diff(tilts[tilts < math.pi]) > 0)
    for deg in (5.0, 30.0, 70.0, 89.0, 120.0):
        k = L.k1_for_theta_tilde(math.radians(deg), params)
        assert math.degrees(L.theta_tilde(k, params)) == pytest.approx(deg, rel=1e-10)
        assert abs(L.kinetic_coefficient(math.radians(deg), k, params)) < SAME_FORMULA


def test_small_robot_tilts_below_ninety_degrees_have_a_k1_below_one():
    low, high = L.tilt_range(HOBBY)
    assert math.degrees(low) < 3.0 and high == math.pi
    k70 = L.k1_for_theta_tilde(math.radians(70.0), HOBBY)
    assert L.k1_lower_bound(HOBBY) < k70 < 1.0
    assert L.theta_tilde(1.0, HOBBY) > math.radians(96.0)  # why k1 > 1 could not reach 70
    gains = lfb_gains(HOBBY, "designed", math.radians(70.0), "reaction")
    assert gains.k1 == k70
    assert math.degrees(L.LFBReactionController(HOBBY, gains).theta_tilde) == pytest.approx(70.0)


def test_a_k1_at_or_below_the_bound_is_refused_with_the_bound():
    k_min = L.k1_lower_bound(HOBBY)
    with pytest.raises(ValueError, match=r"k1 of the reaction plant's law must be greater than"):
        L.design_lfb_reaction(HOBBY, k1=k_min)
    with pytest.raises(ValueError, match=r"theta_tilde of the reaction plant must be in \(2\.4"):
        L.design_lfb_reaction(HOBBY, math.radians(1.0))


# ------------------------------------------------------------ along trajectories (DOP853)

CTRL = L.LFBReactionController(HOBBY, L.design_lfb_reaction(HOBBY, math.radians(70.0)))


def _run(state0, t_final):
    def rhs(_t, x):
        return model.dynamics(HOBBY, x, float(CTRL(x).torque), "reaction")

    grid = np.linspace(0.0, t_final, int(round(t_final / 1e-3)) + 1)
    sol = solve_ivp(
        rhs, (0.0, t_final), state0, method="DOP853", rtol=1e-10, atol=1e-12, t_eval=grid
    )
    assert sol.status == 0, sol.message
    return sol


@pytest.mark.parametrize(
    "state0",
    [[0.0, 0.0, math.radians(69.0), 0.0], [0.0, 0.0, math.radians(20.0), 0.0],
     [0.0, 0.2, math.radians(-40.0), 1.0]],
    ids=["69deg", "20deg", "-40deg-moving"],
)  # fmt: skip
def test_hobby_robot_V1_decreases_from_starts_inside_the_certified_region(state0):
    assert CTRL.in_region(state0)
    sol = _run(state0, 3.0)
    states = sol.y.T
    v1 = CTRL.lyapunov(states)
    assert np.max(np.diff(v1)) < V1_INCREASE
    assert np.all(np.abs(states[:, 2]) < CTRL.theta_tilde)  # the region is invariant
    g = CTRL.gains
    z = L.Z(states[:, 1] / HOBBY.speed_scale, states[:, 2], states[:, 3] * HOBBY.time_scale, g,
            HOBBY)  # fmt: skip
    dissipated = cumulative_trapezoid(g.kv * z**2, sol.t / HOBBY.time_scale, initial=0.0)
    assert np.max(np.abs(v1 - v1[0] + dissipated)) < V1_IDENTITY * max(1.0, v1[0])
    assert abs(states[-1, 2]) < math.radians(1.0)
    assert not CTRL.in_region([0.0, 0.0, math.radians(70.5), 0.0])


@pytest.mark.parametrize(("name", "deg"), [("hobby", 70.0), ("paper", 60.0)])
def test_the_c_engine_runs_a_law_with_k1_below_one_like_numpy(name, deg):
    """libtwr's reaction law bounds k1 by P(0) > guard as Python does (k1 = 0.611 and 0.800
    here), so engine 'auto' can run these designs in C, member for member like numpy."""
    from test_cengine import assert_same
    from twr import simulate
    from twr.sim.c import binding as cengine

    if not cengine.available():
        pytest.skip("the C extension is not built (make venv builds it)")
    params = preset(name)
    ctrl = L.LFBReactionController(params, L.design_lfb_reaction(params, math.radians(deg)))
    assert ctrl.gains.k1 < 1.0
    x0 = np.array([[0.0, 0.0, math.radians(t), w] for t in (-50.0, 10.0, 40.0) for w in (0.0, 1.0)])
    kw = dict(params=params, controller=ctrl, initial_state=x0, t_final=1.5, plant="reaction")
    a = simulate(engine="numpy", **kw)
    b = simulate(engine="c", **kw)
    assert b.meta["engine"] == "c" and simulate(engine="auto", **kw).meta["engine"] == "c"
    assert_same(a, b)
