"""The turning plant derived with sympy.physics.mechanics (Lagrange's equations with the three
rolling constraints as nonholonomic constraints and their multipliers), checked symbolically
against the closed form of twr.plants.turning; its reduction to the reaction plant, its
linearisation's blocks, and energy conservation along a tight DOP853 run."""

from functools import cache
from types import SimpleNamespace

import numpy as np
import pytest
import sympy as sp
from scipy.integrate import solve_ivp
from sympy.physics import mechanics as me

from tolerances import (
    EQUIVALENT_FORMULATIONS,
    FINITE_DIFFERENCE,
    SAME_FORMULA,
    TURNING_ENERGY_DRIFT,
    TURNING_POSE,
)
from turning_model import SYM, W, Wd, cpsi, cth, model, spsi, sth, tL, tR, v, vd, w, wd
from twr import preset
from twr.plants import reaction, turning


class Angle(sp.Symbol):
    """A sympy symbol that numpy's sin and cos accept (they call the element's own method), so
    the package's numpy functions can be evaluated on symbols."""

    def sin(self):
        return sp.sin(self)

    def cos(self):
        return sp.cos(self)


theta = Angle("theta", real=True)
PARAMS = SimpleNamespace(**SYM, require_turning=lambda user: None)


@cache
def derived():
    """The reduced equations R(vdot, omegadot, Wdot) = 0 (forward, pitch, yaw): Lagrange's
    equations with multipliers in (X, Y, psi, theta, phi_L, phi_R), projected on the admissible
    motions (s, theta, psi) so that the multipliers drop out (Maggi's form), with the
    constraints substituted, sin and cos of theta as the symbols s, c."""
    mdl = model()
    lm = me.LagrangesMethod(
        mdl.lagrangian, mdl.q, forcelist=mdl.forces, frame=mdl.N, nonhol_coneqs=mdl.constraints
    )
    eqs = [mdl.substitute(e) for e in lm.form_lagranges_equations()]
    r, d = SYM["r"], SYM["d"]
    # columns: the motions along s, theta and psi (dX, dY, dpsi, dtheta, dphi_L, dphi_R)
    S = sp.Matrix(
        [[cpsi, 0, 0], [spsi, 0, 0], [0, 0, 1], [0, 1, 0], [1 / r, 0, -d / r], [1 / r, 0, d / r]]
    )
    reduced = [sp.expand(sum(S[i, j] * eqs[i] for i in range(6))) for j in range(3)]
    return [_trig_reduce(e) for e in reduced], list(lm.lam_vec)


def _trig_reduce(expr):
    """``expr`` reduced modulo c^2 + s^2 = 1 for theta and psi (a polynomial remainder)."""
    expr = sp.expand(expr)
    _, rem = sp.reduced(
        expr, [cpsi**2 + spsi**2 - 1, cth**2 + sth**2 - 1], cpsi, spsi, cth, sth, sp.sin(theta)
    )
    return sp.expand(rem)


def _sym(x):
    return sp.sympify(np.asarray(x, dtype=object).item())


def _module(psidot=W, tau_l=tL, tau_r=tR):
    state = np.array([0, v, theta, w, 0, psidot], dtype=object)
    return [_sym(a) for a in turning.accelerations(PARAMS, state, tau_l, tau_r)]


def _as_cs(expr):
    return sp.expand(expr.subs({sp.sin(theta): sth, sp.cos(theta): cth}))


def test_the_derivation_has_no_multipliers_left():
    reduced, lams = derived()
    assert not any(e.has(*lams) for e in reduced)
    assert all(e.has(vd) or e.has(Wd) for e in reduced)


def test_the_closed_form_solves_the_derived_equations():
    """The module's (vdot, thetaddot, psiddot) put into the derived equations leave no residual
    (cleared of the denominators det and J, then reduced modulo s^2 + c^2 = 1)."""
    reduced, _ = derived()
    vdot, thdd, psidd = (_as_cs(x) for x in _module())
    for equation in reduced:
        residual = sp.together(equation.subs({vd: vdot, wd: thdd, Wd: psidd}))
        assert _trig_reduce(sp.numer(residual)) == 0


def test_the_derived_equations_have_the_nonholonomic_terms():
    """T1 has -M l s psidot^2, T3 has M l s v psidot and 2 (M l^2 + Ixx - Izz) s c thetadot
    psidot, T2 has -(M l^2 + Ixx - Izz) s c psidot^2: each coefficient read off the derivation."""
    (forward, pitch, yaw), _ = derived()
    M, l, Ixx, Izz = SYM["M"], SYM["l"], SYM["Ixx"], SYM["Izz"]
    k = M * l**2 + Ixx - Izz
    assert sp.expand(forward.coeff(W, 2) + M * l * sth) == 0
    assert sp.expand(pitch.coeff(W, 2) + k * sth * cth) == 0
    assert sp.expand(yaw.coeff(W, 1).coeff(v, 1) - M * l * sth) == 0
    assert sp.expand(yaw.coeff(W, 1).coeff(w, 1) - 2 * k * sth * cth) == 0


def test_without_yaw_and_with_equal_torques_it_is_the_reaction_plant():
    """tau_L = tau_R = T/2 and psidot = 0: the module's (vdot, thetaddot) are the reaction
    plant's (xddot, thetaddot) of reaction.py exactly, and psiddot is 0."""
    T = sp.Symbol("T", real=True)
    vdot, thdd, psidd = _module(psidot=0, tau_l=T / 2, tau_r=T / 2)
    # reaction.accelerations takes a numeric torque: it is affine in T (its mass matrix does
    # not depend on T), so its values at T = 0, 1 give it for every T (and T = 2 checks that)
    at = [
        [sp.nsimplify(_sym(x)) for x in reaction.accelerations(PARAMS, theta, w, k)]
        for k in (0, 1, 2)
    ]
    xdd, thdd_r = (at[0][i] + (at[1][i] - at[0][i]) * T for i in (0, 1))
    assert all(sp.simplify(2 * at[1][i] - at[0][i] - at[2][i]) == 0 for i in (0, 1))
    assert sp.simplify(vdot - xdd) == 0
    assert sp.simplify(thdd - thdd_r) == 0
    assert sp.simplify(psidd) == 0
    # and the derived equations reduce to eqs. 1r and 2 of the reaction plant
    (forward, pitch, yaw), _ = derived()
    at = {W: 0, Wd: 0, tL: T / 2, tR: T / 2}
    M, m, I, Ip, l, r, g = (SYM[k] for k in "M m I Ip l r g".split())
    eq1r = M * l * cth * vd + (M * l**2 + Ip) * wd - M * g * l * sth + T
    eq2 = r * (M + m) * vd + M * l * r * cth * wd - M * l * r * sth * w**2 + (I / r) * vd - T
    assert sp.expand(pitch.subs(at) - eq1r) == 0
    assert sp.expand(r * forward.subs(at) - eq2) == 0
    assert sp.expand(yaw.subs(at)) == 0


def _derived_linearisation():
    """A (6x6) and B (6x2) of the derived equations at the upright at rest, symbolic."""
    reduced, _ = derived()
    mass, forcing = sp.linear_eq_to_matrix(reduced, [vd, wd, Wd])
    acc = mass.LUsolve(forcing)
    th = sp.Symbol("th")
    acc = acc.subs({sth: sp.sin(th), cth: sp.cos(th)})
    x = [sp.Symbol("s_"), v, th, w, sp.Symbol("psi_"), W]
    rows = {1: acc[0], 3: acc[1], 5: acc[2]}
    at = {v: 0, th: 0, w: 0, W: 0, tL: 0, tR: 0}
    A = sp.zeros(6, 6)
    B = sp.zeros(6, 2)
    A[0, 1] = A[2, 3] = A[4, 5] = 1
    for i, f in rows.items():
        for j, xj in enumerate(x):
            A[i, j] = sp.diff(f, xj).subs(at)
        B[i, 0], B[i, 1] = sp.diff(f, tL).subs(at), sp.diff(f, tR).subs(at)
    return A, B


@pytest.mark.parametrize("name", ["paper", "hobby"])
def test_the_linearisation_splits_into_the_reaction_plants_block_and_a_yaw_block(name):
    params = preset(name)
    A, B = turning.linearise(params)
    values = {SYM[k]: getattr(params, k) for k in SYM}
    A_sym, B_sym = _derived_linearisation()
    A_derived = np.array(A_sym.subs(values), dtype=float)
    B_derived = np.array(B_sym.subs(values), dtype=float)
    scale = np.max(np.abs(A_derived)), np.max(np.abs(B_derived))
    assert np.max(np.abs(A - A_derived)) <= EQUIVALENT_FORMULATIONS * scale[0]
    assert np.max(np.abs(B - B_derived)) <= EQUIVALENT_FORMULATIONS * scale[1]
    # the derived A has no coupling between (s, v, theta, thetadot) and (psi, psidot)
    assert not A_derived[:4, 4:].any() and not A_derived[4:, :4].any()
    assert not B_derived[4, :].any() and B_derived[5, 0] == -B_derived[5, 1] != 0.0
    A4, B4 = reaction.PLANT.linearise(params)
    assert np.max(np.abs(A[:4, :4] - A4)) <= SAME_FORMULA * np.max(np.abs(A4))
    for column in (0, 1):  # T = tau_L + tau_R: each motor's column is the planar B
        assert np.max(np.abs(B[:4, column] - B4[:, 0])) <= SAME_FORMULA * np.max(np.abs(B4))
    J0 = turning.yaw_inertia(params, 0.0)
    assert B[5, 1] == pytest.approx(params.d / (params.r * J0), rel=SAME_FORMULA)


@pytest.mark.parametrize("name", ["paper", "hobby"])
def test_energy_is_conserved_unforced_while_it_spins_and_pitches(name):
    params = preset(name)
    x0 = np.array([0.0, 0.4, 0.3, -1.0, 0.0, 3.0, 0.0, 0.0])

    def rhs(_t, x):
        return turning.derivatives(params, x, 0.0, 0.0)

    run = solve_ivp(rhs, (0.0, 1.5), x0, method="DOP853", rtol=1e-12, atol=1e-12, dense_output=True)
    assert run.success
    states = run.sol(np.linspace(0.0, 1.5, 301)).T
    # it does spin and pitch: the heading turns and the pitch and yaw rate change
    assert abs(states[-1, turning.PSI]) > 1.0
    assert np.ptp(states[:, turning.THETA]) > 0.5 and np.ptp(states[:, turning.PSIDOT]) > 0.1
    energy = turning.energy(params, states)
    scale = np.max(np.abs(energy - params.M * params.g * params.l)) + abs(energy[0])
    assert np.max(np.abs(energy - energy[0])) <= TURNING_ENERGY_DRIFT * scale
    # the pose follows the heading: X, Y integrate v cos psi, v sin psi
    assert np.all(np.isfinite(states[:, turning.POSE_X :]))


def test_energy_changes_by_the_motors_work():
    """Forced, E rises at the motors' power T v / r + Delta d psidot / r - T thetadot (a
    central difference of E along the flow at a random state)."""
    params = preset("hobby")
    rng = np.random.default_rng(23)
    x = np.concatenate([rng.normal(size=6) * [1, 0.5, 0.3, 1, 1, 2], [0.0, 0.0]])
    tau_l, tau_r = 0.3, -0.1
    h = 1e-6
    f = turning.derivatives(params, x, tau_l, tau_r)
    rate = (turning.energy(params, x + h * f) - turning.energy(params, x - h * f)) / (2 * h)
    T, delta = tau_l + tau_r, tau_r - tau_l
    v_, thd, psid = x[turning.V], x[turning.THETADOT], x[turning.PSIDOT]
    power = T * v_ / params.r + delta * params.d * psid / params.r - T * thd
    assert abs(rate - power) <= FINITE_DIFFERENCE * (abs(power) + 1.0)


@pytest.mark.parametrize(("speed", "rate"), [(1.0, 2.0), (-0.5, 1.0), (0.8, -3.0)])
def test_a_steady_turn_drives_a_circle(speed, rate):
    """Upright, unforced, at speed V and yaw rate W every acceleration is zero, and the pose
    runs on the circle of radius V / W: X = (V/W) sin(W t), Y = (V/W) (1 - cos(W t))."""
    params = preset("hobby")
    x0 = np.array([0.0, speed, 0.0, 0.0, 0.0, rate, 0.0, 0.0])
    period = 2 * np.pi / abs(rate)

    def rhs(_t, x):
        return turning.derivatives(params, x, 0.0, 0.0)

    run = solve_ivp(
        rhs, (0.0, period), x0, method="DOP853", rtol=1e-12, atol=1e-12, dense_output=True
    )
    t = np.linspace(0.0, period, 50)
    states = run.sol(t).T
    radius = speed / rate
    assert np.all(states[:, turning.THETA] == 0.0)
    circle = np.stack([radius * np.sin(rate * t), radius * (1 - np.cos(rate * t))], axis=-1)
    error = np.max(np.abs(states[:, turning.POSE_X :] - circle))
    assert error <= TURNING_POSE * abs(radius)
    assert states[-1, turning.PSI] == pytest.approx(2 * np.pi * np.sign(rate), rel=TURNING_POSE)
