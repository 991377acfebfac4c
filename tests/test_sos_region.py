"""The SOS certificate of the LQR loop (twr.analysis.sos_region): its polynomials against the
plants, the constraints that tie sin and cos to theta, and the certificate on the paper plant
checked by sampling, with a level that is too large refused."""

import math

import numpy as np
import pytest

from tolerances import SOS_POLYNOMIALS_VS_PLANT
from twr.analysis import sos_region
from twr.controllers import LQRController
from twr.design import LQR_BASE_WEIGHTS, lqr_family
from twr.params import preset
from twr.plants import get_plant
from twr.plants.model import THETA, THETADOT, XDOT
from twr.sim.simulate import SimStatus, simulate

PARAMS = preset("paper")


@pytest.mark.parametrize("plant", ["paper", "reaction"])
def test_loop_polynomials_are_the_plant_times_minus_det(plant):
    ctrl = lqr_family(PARAMS)
    D, De, Dw = sos_region.closed_loop_polynomials(PARAMS, ctrl.K, plant)
    rng = np.random.default_rng(3)
    n = 200
    st = np.zeros((n, 4))
    st[:, XDOT] = rng.uniform(-2, 2, n)
    st[:, THETA] = rng.uniform(-math.pi, math.pi, n)
    st[:, THETADOT] = rng.uniform(-5, 5, n)
    th = st[:, THETA]
    pts = np.stack([st[:, XDOT], th, st[:, THETADOT], np.sin(th), 1 - np.cos(th)], axis=-1)
    d = D(pts)
    assert np.all(d > 0), "D = -det of the mass matrix is positive for every pitch"
    xdd, thdd = get_plant(plant).accelerations(PARAMS, th, st[:, THETADOT], ctrl(st).torque)
    for poly, acc in ((De, xdd), (Dw, thdd)):
        err = np.abs(poly(pts) / d - acc) / (1 + np.abs(acc))
        assert err.max() < SOS_POLYNOMIALS_VS_PLANT


def test_the_constraints_hold_for_every_pitch():
    th = np.linspace(-2 * math.pi, 2 * math.pi, 20001)
    s, h = np.sin(th), 1 - np.cos(th)
    assert np.all(th**2 / 2 - h >= -1e-15)  # cos >= 1 - th^2/2
    assert np.all(h - th**2 / 2 + th**4 / 24 >= -1e-15)  # cos <= 1 - th^2/2 + th^4/24
    assert np.all(th**6 / 36 - (s - th) ** 2 >= -1e-15)  # |sin - th| <= |th|^3/6


@pytest.fixture(scope="module")
def paper_certificate():
    ctrl = lqr_family(PARAMS)
    return ctrl, sos_region.certify_lqr(PARAMS, ctrl, plant="paper")


@pytest.mark.slow
def test_paper_certificate_is_exact_and_verified_by_sampling(paper_certificate):
    ctrl, cert = paper_certificate
    assert cert.rho > 0 and cert.gram["passed"], cert.gram
    assert all(cert.gram["cases"]["unlimited"]["checks"].values())
    check = cert.sampling
    assert check["passed"] and cert.verified, check
    assert check["runs_completed"] == check["n_runs"] and check["max_vdot_over_z2"] < 0
    # The bisection bracket is the one reported: rho feasible, the next level refused.
    b = cert.bisection
    assert b["rho_feasible"] == cert.rho
    assert b["rho_infeasible"] is None or b["rho_infeasible"] / cert.rho - 1 <= b["rel_tol"]
    # Every level tried is reported, each with the solver's status.
    assert len(b["levels"]) == b["steps"]
    assert max(v["rho_rad2"] for v in b["levels"] if v["feasible"]) == cert.rho
    assert all(v["status"]["unlimited"] for v in b["levels"])
    # The certified rest tilt, simulated: it comes back.
    start = np.zeros(4)
    start[THETA] = math.radians(cert.certified_tilt_deg)
    traj = simulate(params=PARAMS, controller=ctrl, initial_state=start, t_final=10.0, dt=2e-3)
    assert traj.status == SimStatus.COMPLETED and abs(traj.theta[-1]) < math.radians(0.5)


def _rho_where_vdot_turns(ctrl, cert, n=100000):
    """The smallest V among dense states where dV/dt >= 0 (an upper bound on any valid
    level of this V)."""
    rng = np.random.default_rng(11)
    big = 4.0 * cert.rho
    Lc = np.linalg.cholesky(cert.P)
    u = rng.standard_normal((n, 3))
    u *= (rng.uniform(0, 1, n) ** (1 / 3) / np.linalg.norm(u, axis=1))[:, None]
    z = math.sqrt(big) * np.linalg.solve(Lc.T, u.T).T
    rising = sos_region.lyapunov_derivative(PARAMS, ctrl, cert, z) >= 0
    assert rising.any(), "the test needs a level where V rises somewhere"
    return float(cert.V(z[rising]).min())


@pytest.mark.slow
def test_a_too_large_level_is_refused(paper_certificate):
    ctrl, cert = paper_certificate
    bound = _rho_where_vdot_turns(ctrl, cert)
    # Sound: the SOS level lies below every level where V rises somewhere, and so does the
    # level the bisection found infeasible.
    assert cert.rho < bound
    assert cert.bisection["rho_infeasible"] < bound
    too_large = sos_region.verify_by_sampling(PARAMS, ctrl, cert, rho=1.05 * bound)
    assert not too_large["passed"]
    assert too_large["max_vdot_over_z2"] > 0
    wrong = sos_region.SosCertificate(**{**cert.__dict__, "rho": 1.05 * bound})
    wrong.sampling = too_large
    assert not wrong.verified


@pytest.mark.slow
def test_a_torque_limited_certificate_covers_saturated_states():
    """With |T| <= 300 N m the linear and the saturated cases are both certified (three
    levels of the bisection keep the test short), checked exactly and by sampling the
    saturated loop, and the set reaches states where the law saturates."""
    ctrl = lqr_family(PARAMS)
    limit = 300.0
    cert = sos_region.certify_lqr(PARAMS, ctrl, plant="paper", torque_limit=limit, max_steps=3)
    assert cert.rho > 0 and cert.verified, (cert.bisection, cert.gram, cert.sampling)
    assert set(cert.gram["cases"]) == {"linear", "saturated"}
    assert cert.sampling["passed"] and cert.torque_limit == limit
    K = ctrl.K
    peak = math.sqrt(cert.rho * K @ np.linalg.solve(cert.P, K))  # max |K z| on the set
    assert peak > limit


@pytest.mark.slow
def test_reaction_plant_certificate_is_verified():
    """The baseline LQR designed for the reaction plant: certified exactly and by sampling
    its own loop, and its rest tilt comes back on that plant."""
    w = LQR_BASE_WEIGHTS
    ctrl = LQRController.lqr(
        PARAMS, q=(w["q_speed"], w["q_pitch"], w["q_rate"]), r=w["r"], plant="reaction"
    )
    cert = sos_region.certify_lqr(PARAMS, ctrl, plant="reaction")
    assert cert.rho > 0 and cert.verified, (cert.gram, cert.sampling)
    assert cert.sampling["runs_completed"] == cert.sampling["n_runs"]
    start = np.zeros(4)
    start[THETA] = math.radians(cert.certified_tilt_deg)
    traj = simulate(
        params=PARAMS, controller=ctrl, initial_state=start, t_final=10.0, dt=2e-3,
        plant="reaction",
    )  # fmt: skip
    assert traj.status == SimStatus.COMPLETED and abs(traj.theta[-1]) < math.radians(0.5)
