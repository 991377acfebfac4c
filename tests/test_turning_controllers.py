"""The laws of the turning plant (twr.controllers.lfb_turning, lqr_turning): the turning LFB's
construction checked symbolically, its pieces against the plant's equations at random states,
its reduction to the reaction law without yaw, its certified sets; the turning LQR against the
planar LQR beside a scalar yaw LQR."""

import math
import pathlib
import re

import numpy as np
import pytest
import sympy as sp

from tolerances import EQUIVALENT_FORMULATIONS, QUOTED_LAST_DIGIT, RICCATI_RESIDUAL, SAME_FORMULA
from twr import RobotParams, preset
from twr.controllers import lfb_reaction
from twr.controllers import lfb_turning as L
from twr.controllers.lqr import LQRController
from twr.controllers.lqr_turning import LQRTurningController, reduced_linearisation
from twr.design import default_yaw_gain, lfb_turning, lqr_default_weights, lqr_turning
from twr.plants import turning
from twr.plants.turning import PSIDOT, THETA, THETADOT, V

PRESETS = ("paper", "hobby")
ROOT = pathlib.Path(__file__).resolve().parents[1]

# the normalised symbols of the law
a, e, rho, kap, k1, kd, kv, kw = sp.symbols("a e rho kappa k1 kd kv kw", positive=True)
th, thp, psp, qp, qpr, v, u = sp.symbols("theta thetap psip qp qpref v u", real=True)
S_, C_ = sp.symbols("S C")
s, c = sp.sin(th), sp.cos(th)
D, n = 1 + a + rho * c, c + rho * e
PFL_U = (
    ((1 + a) * e - c**2) * v + s * c - (1 + a) * s * thp**2 + s * psp**2 * (kap * c**2 - (1 + a))
) / D
PITCH = (s * (1 + rho * thp**2 + (kap * c + rho) * psp**2) - n * v) / D
MU = k1 * n - rho / (1 + a)
P = k1 * n**2 - (1 + a + 2 * rho * c + rho**2 * e) / (1 + a)
G = rho * (1 - c) + kap * s**2 / 2
V0 = P * thp**2 / 2 + ((1 - c) + psp**2 * G) / (1 + a)
W = (qp - qpr) / (1 + a) + MU * thp
V1 = kd * V0 + kw * W**2 / 2
Z = kd * n * thp + kw * W
GAMMA = -P / D
DRIFT = -k1 * s * thp**2 + MU * s * (1 + rho * thp**2) / D + MU * s * (kap * c + rho) * psp**2 / D


def _vanishes(expr) -> bool:
    """Whether ``expr``, a rational function of sin and cos theta, is 0 (its numerator reduced
    modulo sin^2 + cos^2 - 1)."""
    expr = sp.together(expr).subs({sp.sin(th): S_, sp.cos(th): C_})
    numerator = sp.expand(sp.numer(expr))
    return sp.reduced(numerator, [S_**2 + C_**2 - 1], S_, C_)[1] == 0


def test_the_pfl_and_the_pitch_acceleration_solve_the_normalised_equations():
    """With q'' = v, the law's u and theta'' satisfy the normalised T1 and T2 (docstring of
    twr.controllers.lfb_turning)."""
    t1 = e * v + c * PITCH - s * thp**2 - PFL_U - s * psp**2
    t2 = c * v + (1 + a) * PITCH - s + rho * PFL_U - kap * s * c * psp**2
    assert _vanishes(t1) and _vanishes(t2)


def test_at_a_constant_yaw_rate_dV1_is_Z_times_dW():
    """dV1/dtau = Z (gamma v + drift) for every v at a constant psi': the construction of the
    reaction law goes through with the raised potential, so the law gives -kv Z^2."""
    dv1 = sp.diff(V1, qp) * v + sp.diff(V1, th) * thp + sp.diff(V1, thp) * PITCH
    assert _vanishes(dv1 - Z * (GAMMA * v + DRIFT))  # so v = -(kv Z + drift)/gamma gives -kv Z^2


def test_a_changing_yaw_rate_adds_kd_G_over_1_plus_a():
    """d V1 / d(psi'^2) = kd G / (1+a) >= 0: what a yaw transient adds to dV1/dtau."""
    assert _vanishes(sp.diff(V1, psp) - 2 * psp * kd * G / (1 + a))


def _normalised_case(params, rng, size=7):
    """Random normalised (q', theta, theta', psi', q'_ref) and the robot's groups."""
    groups = dict(zip((a, e, rho), lfb_reaction.groups(params), strict=True), kappa=L.kappa(params))
    values = {
        qp: rng.normal(0, 0.5, size),
        th: rng.uniform(-1.2, 1.2, size),
        thp: rng.normal(0, 1.0, size),
        psp: rng.normal(0, 1.0, size),
        qpr: rng.normal(0, 0.3, size),
    }
    return groups, values


@pytest.mark.parametrize("name", PRESETS)
def test_the_module_functions_are_the_symbolic_ones(name):
    params = preset(name)
    gains = lfb_reaction.design_lfb_reaction(params, math.radians(80))
    groups, x = _normalised_case(params, np.random.default_rng(1))
    subs = {
        a: groups[a],
        e: groups[e],
        rho: groups[rho],
        kap: groups["kappa"],
        k1: gains.k1,
        kd: gains.kd,
        kw: gains.kw,
    }
    args = (qp, th, thp, psp, qpr)
    for expr, module in (
        (V0, L.V0(x[th], x[thp], x[psp], gains.k1, params)),
        (DRIFT, L.drift(x[th], x[thp], x[psp], gains.k1, params)),
        (V1, L.V1(x[qp], x[th], x[thp], x[psp], gains, params, x[qpr])),
        (PFL_U.subs(v, qp), L.pfl_input(params, x[th], x[thp], x[psp], x[qp])),
    ):
        f = sp.lambdify(args, expr.subs(subs), "numpy")
        np.testing.assert_allclose(
            module, f(*(x[k] for k in args)), rtol=SAME_FORMULA * 10, atol=1e-13
        )


def _states(rng, size=9):
    x = np.zeros((size, 8))
    x[:, V] = rng.normal(0, 1.0, size)
    x[:, THETA] = rng.uniform(-1.0, 1.0, size)
    x[:, THETADOT] = rng.normal(0, 1.5, size)
    x[:, 4] = rng.uniform(-3, 3, size)
    x[:, PSIDOT] = rng.normal(0, 1.5, size)
    return x


@pytest.mark.parametrize("name", PRESETS)
def test_on_the_plant_the_wheels_accelerate_as_commanded_and_the_yaw_rate_decays(name):
    """The torques of the law on the turning plant's own equations: q'' = v (the PFL's aim),
    the pitch acceleration the law's model predicts, psiddot = -k (psidot - psidot_ref)."""
    params = preset(name)
    law = lfb_turning(params, math.radians(80))
    x = _states(np.random.default_rng(2))
    speed_ref, yaw_ref = 0.4, -0.7
    out = law(x, speed_ref, yaw_ref)
    vdot, thetaddot, psiddot = turning.accelerations(params, x, out.tau_left, out.tau_right)
    _, q1, th1, thp1, psp1, qr1, _ = law._normalised(x, speed_ref, yaw_ref)
    command = L.law_v(q1, th1, thp1, psp1, law.gains, params, qr1)
    np.testing.assert_allclose(vdot / params.g, command, atol=EQUIVALENT_FORMULATIONS)
    planar = lfb_reaction.reaction.pfl_accelerations(params, th1, thp1, command)[1]
    predicted = (planar + L.turn_pitch_acceleration(th1, psp1, params)) / params.time_scale**2
    np.testing.assert_allclose(thetaddot, predicted, rtol=EQUIVALENT_FORMULATIONS, atol=1e-9)
    np.testing.assert_allclose(psiddot, -law.yaw_gain * (x[:, PSIDOT] - yaw_ref), atol=1e-9)


@pytest.mark.parametrize("name", PRESETS)
def test_without_yaw_it_is_the_reaction_law_and_the_planar_variant_ignores_the_turn(name):
    params = preset(name)
    turning_law = lfb_turning(params, math.radians(80))
    planar_law = lfb_turning(params, math.radians(80), variant="planar")
    x = _states(np.random.default_rng(3))
    reaction_torque = turning_law.planar(x[:, :4], 0.3).torque
    still = x.copy()
    still[:, PSIDOT] = 0.0
    for law, state in ((turning_law, still), (planar_law, x)):
        out = law(state, 0.3, 0.0)
        np.testing.assert_allclose(
            out.tau_left + out.tau_right, reaction_torque, rtol=SAME_FORMULA, atol=1e-9
        )
    np.testing.assert_allclose(
        turning_law.lyapunov(still, 0.3), turning_law.planar_lyapunov(still, 0.3), rtol=SAME_FORMULA
    )
    assert not np.allclose(turning_law(x, 0.3, 0.0).tau_left, planar_law(x, 0.3, 0.0).tau_left)


@pytest.mark.parametrize("name", PRESETS)
def test_the_planar_certified_set_lies_in_the_certified_set_of_every_turn(name):
    """V1 at a yaw rate exceeds the planar V1 by kd psi'^2 G/(1+a) <= the rise of the level:
    a start certified without turning stays certified at any constant yaw rate."""
    params = preset(name)
    law = lfb_turning(params, math.radians(70))
    rng = np.random.default_rng(4)
    x = _states(rng, 400) * [1, 1, 1.3, 4, 1, 1, 1, 1]
    planar = law.planar.in_region(x[:, :4], 0.0)
    assert 20 < planar.sum() < 380  # both kinds are sampled
    for rate in (0.5, 3.0, -2.0):
        x[:, PSIDOT] = 0.0  # from no yaw, spun up to the rate by the yaw loop
        assert np.all(law.in_region(x, 0.0, rate)[planar])
        x[:, PSIDOT] = rate  # at the rate all along
        assert np.all(law.in_region(x, 0.0, rate)[planar])
    # the level grows with the slowest |yaw rate| of the transient; 0 when it changes sign
    assert law.omega1_level(2.0) > law.omega1_level(1.0) > law.omega1_level(0.0)
    x[:, PSIDOT] = 2.0
    tilted = np.abs(x[:, THETA]) < law.certified_tilt
    for ref, slowest in ((1.0, 1.0), (3.0, 2.0), (-2.0, 0.0)):
        expected = tilted & (law.lyapunov(x, 0.0) < law.omega1_level(slowest))
        np.testing.assert_array_equal(law.in_region(x, 0.0, ref), expected)


def test_a_robot_wide_in_yaw_is_not_certified_and_a_planar_robot_is_refused():
    wide = preset("paper").replace(Izz=40.0)  # M l^2 + Ixx = 3.3 kg m^2 < Izz
    law = lfb_turning(wide, math.radians(70))
    assert L.certificate_condition(law.gains.k1, wide) < 0
    with pytest.raises(ValueError, match="kappa cos"):
        law.in_region(np.zeros(8), 0.0, 1.0)
    planar = RobotParams(**preset("paper").to_dict())
    with pytest.raises(ValueError, match="turning parameters"):
        lfb_turning(planar)
    with pytest.raises(ValueError, match="yaw_gain must be a finite number > 0"):
        L.LFBTurningController(preset("paper"), law.gains, math.nan)


@pytest.mark.parametrize("name", PRESETS)
def test_the_turning_lqr_is_the_planar_lqr_beside_a_yaw_lqr(name):
    """With R = 2 r per wheel the T channel is the reaction plant's planar LQR of weight r, and
    the yaw rate a scalar LQR of psiddot = b Delta with weights q_w and r on Delta."""
    params = preset(name)
    law = lqr_turning(params)
    q, r = lqr_default_weights(params)
    planar = LQRController.lqr(params, q=q, r=r, plant="reaction")
    np.testing.assert_allclose(law.K[0, :3] + law.K[1, :3], planar.K, rtol=1e-9)
    np.testing.assert_allclose(law.K[0, :3], law.K[1, :3], rtol=SAME_FORMULA)
    A, B = reduced_linearisation(params)
    b = B[3, 1]
    q_w = law.q[3]
    k_delta = math.sqrt(q_w / r)  # Delta = -k_delta (psidot - ref): the scalar Riccati solution
    np.testing.assert_allclose(law.K[1, 3] - law.K[0, 3], k_delta, rtol=1e-9)
    assert b > 0 and np.all(law.closed_loop_eigenvalues().real < 0)
    Q, R = np.diag(law.q), law.r * np.eye(2)
    residual = A.T @ law.P + law.P @ A - law.P @ B @ np.linalg.solve(R, B.T) @ law.P + Q
    assert np.linalg.norm(residual) < RICCATI_RESIDUAL * np.linalg.norm(Q)
    # at the references the law is silent (a steady turn needs no torque)
    x = np.zeros(8)
    x[V], x[PSIDOT] = 0.7, 1.1
    out = law(x, 0.7, 1.1)
    assert out.tau_left == 0.0 and out.tau_right == 0.0


def test_describe_names_the_gains():
    params = preset("hobby")
    lfb, lqr = lfb_turning(params), lqr_turning(params)
    assert lfb.describe()["yaw_gain_per_s"] == default_yaw_gain(params) == 1.0 / params.time_scale
    assert lfb.describe()["theta_tilde_deg"] == pytest.approx(89.0)
    assert set(lqr.describe()) == {"K_left", "K_right", "q", "r"}
    with pytest.raises(ValueError, match="K must be 2 x 4"):
        LQRTurningController(params, np.zeros((1, 4)))


def _quoted(quote: str, value: float) -> bool:
    decimals = len(quote.split(".")[1]) if "." in quote else 0
    return abs(float(quote) - value) <= QUOTED_LAST_DIGIT * 10.0**-decimals


def test_the_figures_docs_turning_quotes_of_the_laws():
    """Sections 7 and 8 of docs/turning.md: the yaw gains, the LQR's poles, kappa and the
    certificate's condition of both presets."""
    text = re.sub(r"\s+", " ", (ROOT / "docs" / "turning.md").read_text())
    num = r"([\d.]+)"
    paper, hobby = preset("paper"), preset("hobby")
    gains = re.search(rf"default_yaw_gain`: {num} s⁻¹ for the paper's robot, {num} s⁻¹", text)
    assert _quoted(gains[1], default_yaw_gain(paper)) and _quoted(gains[2], default_yaw_gain(hobby))
    poles = re.search(
        r"closed-loop poles: ([−\d., ]+) s⁻¹ \(paper\), ([−\d., ]+) s⁻¹ \(hobby\)", text
    )
    for quote, params in zip(poles.groups(), (paper, hobby), strict=True):
        computed = np.sort(-lqr_turning(params).closed_loop_eigenvalues().real)
        quotes = [q.strip().replace("−", "") for q in quote.split(",")]
        assert all(_quoted(q, v) for q, v in zip(quotes, computed, strict=True)), (quotes, computed)
    kappas = re.search(rf"both presets: κ = {num} and {num}\)", text)
    assert _quoted(kappas[1], L.kappa(paper)) and _quoted(kappas[2], L.kappa(hobby))
    cond = re.search(
        rf"`certificate_condition`: {num} for the paper's robot, {num} for the hobby", text
    )
    for quote, params in zip(cond.groups(), (paper, hobby), strict=True):
        assert _quoted(quote, L.certificate_condition(lfb_turning(params).gains.k1, params))
