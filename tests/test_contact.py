"""Contact forces of the no-slip model, the friction bound of recovery from a tilt (closed form
against brute force, and against real runs), lift-off, and ``twr contact``."""

import json
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from tolerances import BRUTE_FORCE_MU, EQUIVALENT_FORMULATIONS, JSON_DIGITS, MOMENTUM_RATE
from twr import LFBController, preset
from twr.cli import main
from twr.controllers import lfb_reaction as L
from twr.design import design_lfb
from twr.hardware import contact as C
from twr.plants import model

PARAMS = preset("paper")
PLANTS = ("paper", "reaction")


def _random(n=30, seed=21):
    rng = np.random.default_rng(seed)
    states = np.stack(
        [np.zeros(n), rng.uniform(-2, 2, n), rng.uniform(-1.4, 1.4, n), rng.uniform(-4, 4, n)],
        axis=-1,
    )
    return states, rng.uniform(-150, 150, n)


@pytest.mark.parametrize("plant", PLANTS)
def test_traction_from_momentum_equals_traction_from_the_wheel(plant):
    states, torques = _random()
    f_t, _ = C.contact_forces(PARAMS, states, torques, plant)
    np.testing.assert_allclose(
        f_t,
        C.wheel_traction(PARAMS, states, torques, plant),
        rtol=EQUIVALENT_FORMULATIONS,
        atol=EQUIVALENT_FORMULATIONS * PARAMS.M * PARAMS.g,
    )


@pytest.mark.parametrize("plant", PLANTS)
def test_forces_are_the_rates_of_momentum_along_a_trajectory(plant):
    """F_t = d/dt [(M+m) xdot + M l c thetadot], F_n - (M+m) g = d/dt [-M l s thetadot]."""

    def torque(t):
        return 30.0 * math.sin(3.0 * t)

    sol = solve_ivp(
        lambda t, x: model.dynamics(PARAMS, x, torque(t), plant),
        (0.0, 1.0),
        [0.0, 0.0, 0.3, 0.0],
        method="DOP853",
        rtol=1e-10,
        atol=1e-12,
        dense_output=True,
    )
    M, m, l = PARAMS.M, PARAMS.m, PARAMS.l

    def momentum(t):
        x = sol.sol(t)
        px = (M + m) * x[1] + M * l * np.cos(x[2]) * x[3]
        pz = -M * l * np.sin(x[2]) * x[3]
        return np.array([px, pz])

    h = 1e-5
    scale = (M + m) * PARAMS.g
    for t in np.linspace(0.1, 0.9, 9):
        rate = (momentum(t + h) - momentum(t - h)) / (2 * h)
        f_t, f_n = C.contact_forces(PARAMS, sol.sol(t), torque(t), plant)
        assert abs(rate[0] - f_t) < MOMENTUM_RATE * scale
        assert abs(rate[1] - (f_n - scale)) < MOMENTUM_RATE * scale


def test_upright_at_rest_needs_no_friction_and_carries_the_weight():
    f_t, f_n = C.contact_forces(PARAMS, np.zeros(4), 0.0, "reaction")
    assert f_t == 0.0 and f_n == pytest.approx((PARAMS.M + PARAMS.m) * PARAMS.g, rel=1e-15)


ROBOTS = {
    "paper": PARAMS,  # the body-held regime A/C
    "heavy_wheels": PARAMS.replace(I=25.0),  # B/D at 85 deg, F_t can vanish at 60 deg
    "flywheel": PARAMS.replace(I=50.0),  # B < 0: the reaction alone turns the body back
}


@pytest.mark.parametrize("robot", sorted(ROBOTS))
@pytest.mark.parametrize("plant", PLANTS)
@pytest.mark.parametrize("deg", [5.0, 28.0, 60.0, 85.0, -40.0])
def test_closed_form_bound_against_brute_force(robot, plant, deg):
    params = ROBOTS[robot]
    closed = C.mu_lower_bound(params, math.radians(deg), plant)
    brute = C.mu_lower_bound_search(params, math.radians(deg), plant, span=1e5)
    assert closed <= brute * (1 + EQUIVALENT_FORMULATIONS)
    assert brute - closed < BRUTE_FORCE_MU * max(closed, 0.1)


def test_paper_plant_bound_is_tan_and_reaction_is_smaller():
    for deg in (10.0, 28.0, 85.0, 86.0):
        th = math.radians(deg)
        assert C.mu_lower_bound(PARAMS, th, "paper") == pytest.approx(math.tan(th), rel=1e-14)
        assert C.mu_lower_bound(PARAMS, th, "reaction") < 0.5 * math.tan(th)


@pytest.mark.parametrize(
    ("plant", "deg"), [("paper", 28.0), ("reaction", 28.0), ("reaction", 85.0)]
)
def test_real_recoveries_demand_at_least_the_bound(plant, deg):
    """A run that turns back (LFB, DOP853) never needs less friction than the bound says."""
    if plant == "paper":
        ctrl = LFBController(PARAMS, design_lfb(PARAMS, math.radians(86.0)))
    else:
        ctrl = L.LFBReactionController(PARAMS, L.design_lfb_reaction(PARAMS, math.radians(89)))
    sol = solve_ivp(
        lambda t, x: model.dynamics(PARAMS, x, float(ctrl(x).torque), plant),
        (0.0, 3.0),
        [0.0, 0.0, math.radians(deg), 0.0],
        method="DOP853",
        rtol=1e-9,
        atol=1e-11,
        t_eval=np.linspace(0, 3, 3001),
    )
    states = sol.y.T
    torques = ctrl(states).torque
    summary = C.contact_summary(PARAMS, sol.t, states, torques, plant)
    # it turned back: the tilt never grew, and it has come down by a good part of the start
    assert np.max(states[:, model.THETA]) <= math.radians(deg) + 1e-9
    assert states[-1, model.THETA] < 0.8 * math.radians(deg)
    assert summary["peak_friction_demand"] >= C.mu_lower_bound(PARAMS, math.radians(deg), plant)
    assert summary["min_normal_force_N"] > 0 and not summary["lifted_off"]


def test_a_fast_spin_lifts_the_wheels_off():
    w = math.sqrt((PARAMS.M + PARAMS.m) * PARAMS.g / (PARAMS.M * PARAMS.l))  # F_n = 0 at theta=0
    states = np.array([[0.0, 0.0, 0.0, r * w] for r in (0.5, 0.99, 1.01, 1.5)])
    assert C.liftoff_index(PARAMS, states, np.zeros(4), "paper") == 2
    summary = C.contact_summary(PARAMS, np.arange(4.0), states, np.zeros(4), "paper")
    assert summary["lifted_off"] and summary["liftoff_time_s"] == 2.0
    assert summary["min_normal_force_N"] < 0 and summary["peak_friction_demand"] == math.inf


def test_bad_plant_and_tilt_are_one_line_errors():
    with pytest.raises(ValueError, match="plant must be one of"):
        C.contact_forces(PARAMS, np.zeros(4), 0.0, "wheels")
    with pytest.raises(ValueError, match=r"pitch0 must be in \(-90, 90\)"):
        C.mu_lower_bound(PARAMS, math.radians(90.0), "paper")


def test_contact_command_json(capsys):
    assert main(["contact", "--plant", "reaction", "--pitch0", "85", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    want = C.mu_lower_bound(PARAMS, math.radians(85.0), "reaction")
    assert out["mu_lower_bound"] == pytest.approx(want, rel=JSON_DIGITS)  # JSON: 15 digits
    assert main(["contact", "--plant", "paper", "--pitch0", "28"]) == 0
    assert "mu >= 0.5317" in capsys.readouterr().out


def test_contact_command_rejects_a_tilt_out_of_range(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["contact", "--plant", "paper", "--pitch0", "90"])
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip()
    assert "--pitch0" in err and "(-90, 90)" in err and "\n" not in err
