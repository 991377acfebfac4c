"""The dimensional model against independent formulations: normalised eqs. 3-4, a generic
linear solve of eqs. 1-2, energy conservation, the linearisation and the holding torque."""

import numpy as np
import pytest

from tolerances import (
    EIGENVALUE_ZERO,
    ENERGY_DRIFT,
    EQUIVALENT_FORMULATIONS,
    FINITE_DIFFERENCE,
    ROUND_TRIP,
)
from twr import preset
from twr.plants import model
from twr.plants.model import THETA, THETADOT, XDOT

PARAMS = preset("paper")
OTHER = PARAMS.replace(M=80.0, Ip=0.2, l=0.9, r=0.3)


def random_states(n=200, seed=0):
    rng = np.random.default_rng(seed)
    states = np.column_stack(
        [
            rng.uniform(-5, 5, n),
            rng.uniform(-3, 3, n),
            rng.uniform(-1.5, 1.5, n),
            rng.uniform(-4, 4, n),
        ]
    )
    return states, rng.uniform(-200, 200, n)


@pytest.mark.parametrize("params", [PARAMS, OTHER])
def test_dimensional_model_solves_eqs_1_and_2(params):
    """Plug the accelerations back into eqs. 1-2 as printed (residuals must vanish)."""
    states, torque = random_states()
    d = model.dynamics(params, states, torque)
    M, m, I, Ip, l, r, g = (params.M, params.m, params.I, params.Ip, params.l, params.r, params.g)
    th, thd, xdd, thdd = states[:, THETA], states[:, THETADOT], d[:, XDOT], d[:, THETADOT]
    eq1 = M * l * np.cos(th) * xdd + (M * l**2 + Ip) * thdd - M * g * l * np.sin(th)
    eq2 = (
        r * (M + m) * xdd
        + M * l * r * np.cos(th) * thdd
        - M * l * r * np.sin(th) * thd**2
        + I / r * xdd
        - torque
    )
    scale = M * g * l + np.abs(torque) + M * l * r * thd**2
    assert np.max(np.abs(eq1) / scale) < EQUIVALENT_FORMULATIONS
    assert np.max(np.abs(eq2) / scale) < EQUIVALENT_FORMULATIONS


@pytest.mark.parametrize("params", [PARAMS, OTHER])
def test_dimensional_and_normalised_models_agree(params):
    states, torque = random_states(seed=1)
    physical = model.dynamics(params, states, torque)
    nstates = model.to_normalised_state(params, states)
    normalised = model.normalised_dynamics(
        params, nstates, model.to_normalised_input(params, torque)
    )
    # d/dt = d/dtau / time_scale; scale back to physical units
    back = model.to_physical_state(params, normalised) / params.time_scale
    np.testing.assert_allclose(
        back, physical, rtol=EQUIVALENT_FORMULATIONS, atol=EQUIVALENT_FORMULATIONS
    )


def test_state_and_input_conversions_round_trip():
    states, torque = random_states(seed=2)
    np.testing.assert_allclose(
        model.to_physical_state(PARAMS, model.to_normalised_state(PARAMS, states)),
        states,
        rtol=ROUND_TRIP,
    )
    np.testing.assert_allclose(
        model.to_physical_input(PARAMS, model.to_normalised_input(PARAMS, torque)),
        torque,
        rtol=ROUND_TRIP,
    )


def _rk4(params, state, torque, dt, steps):
    for _ in range(steps):
        k1 = model.dynamics(params, state, torque)
        k2 = model.dynamics(params, state + 0.5 * dt * k1, torque)
        k3 = model.dynamics(params, state + 0.5 * dt * k2, torque)
        k4 = model.dynamics(params, state + dt * k3, torque)
        state = state + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return state


def test_energy_is_conserved_without_torque():
    states, _ = random_states(n=20, seed=3)
    e0 = model.energy(PARAMS, states)
    end = _rk4(PARAMS, states, 0.0, 1e-3, 5000)
    # the body swings through the bottom (theta past 90 degrees): a real test of the terms
    drift = np.abs(model.energy(PARAMS, end) - e0) / np.abs(e0).max()
    assert np.max(drift) < ENERGY_DRIFT


def test_energy_rate_is_the_torque_power():
    states, torque = random_states(n=50, seed=4)
    h = 1e-6
    d = model.dynamics(PARAMS, states, torque)
    rate = (model.energy(PARAMS, states + h * d) - model.energy(PARAMS, states - h * d)) / (2 * h)
    power = torque * states[:, XDOT] / PARAMS.r
    np.testing.assert_allclose(rate, power, rtol=FINITE_DIFFERENCE, atol=FINITE_DIFFERENCE * 1e3)


def test_linearisation_is_the_jacobian_at_the_upright():
    A, B = model.linearise(PARAMS)
    h = 1e-6
    J = np.column_stack(
        [
            (model.dynamics(PARAMS, h * e, 0.0) - model.dynamics(PARAMS, -h * e, 0.0)) / (2 * h)
            for e in np.eye(4)
        ]
    )
    JB = (model.dynamics(PARAMS, np.zeros(4), h) - model.dynamics(PARAMS, np.zeros(4), -h)) / (
        2 * h
    )
    np.testing.assert_allclose(A, J, rtol=FINITE_DIFFERENCE, atol=FINITE_DIFFERENCE)
    np.testing.assert_allclose(B[:, 0], JB, rtol=FINITE_DIFFERENCE, atol=FINITE_DIFFERENCE)
    # the upright is unstable: one eigenvalue in the right half-plane
    assert np.sum(np.linalg.eigvals(A).real > EIGENVALUE_ZERO) == 1


def test_holding_torque_keeps_the_body_still():
    theta = np.radians([5.0, 28.0, 60.0, 85.0])
    torque = model.holding_torque(PARAMS, theta)
    state = np.column_stack([np.zeros(4), np.zeros(4), theta, np.zeros(4)])
    d = model.dynamics(PARAMS, state, torque)
    np.testing.assert_allclose(d[:, THETADOT], 0.0, atol=EQUIVALENT_FORMULATIONS)
    np.testing.assert_allclose(d[:, XDOT], PARAMS.g * np.tan(theta), rtol=EQUIVALENT_FORMULATIONS)
    # derivation section 7: about 50 N m at 28 degrees, about 1 kN m at 85 degrees
    assert 45 < torque[1] < 55 and 1000 < torque[3] < 1150
