"""The Lyapunov identities checked numerically along simulated trajectories of the
dimensional plant (not of the normalised model the law was derived on)."""

import math

import numpy as np
import pytest
from scipy.integrate import cumulative_trapezoid

from tolerances import CONVERGED_PITCH_DEG, CONVERGED_SPEED, V1_IDENTITY, V1_INCREASE
from twr import LFBController, LFBGains, SimStatus, preset, simulate
from twr.controllers import lfb
from twr.design import design_lfb

PARAMS = preset("paper")
DESIGNED = design_lfb(PARAMS, math.radians(86.0))
STARTS = np.array(
    [
        [0.0, 0.0, math.radians(60.0), 0.0],
        [0.0, 0.3, math.radians(-30.0), 0.5],
        [0.0, -0.2, math.radians(10.0), -1.0],
    ]
)


def _z_along(traj, ctrl, speed_ref):
    qp = traj.xdot / PARAMS.speed_scale
    thetap = traj.thetadot * PARAMS.time_scale
    qref = speed_ref / PARAMS.speed_scale
    return lfb.Z(qp, traj.theta, thetap, ctrl.gains, PARAMS.a, qref, ctrl.variant)


@pytest.mark.parametrize(
    "gains", [DESIGNED, LFBGains(k1=30.0, kd=2.0, kv=0.5, kw=0.3)], ids=["designed", "generic"]
)
@pytest.mark.parametrize("speed_ref", [0.0, 0.5])
def test_V1_never_increases_and_its_identity_holds(gains, speed_ref):
    ctrl = LFBController(PARAMS, gains)
    batch = simulate(
        params=PARAMS,
        controller=ctrl,
        initial_state=STARTS,
        t_final=4.0,
        dt=1e-3,
        speed_ref=speed_ref,
    )
    for i in range(len(batch)):
        traj = batch[i]
        assert traj.status == SimStatus.COMPLETED, traj.message
        v1 = traj.lyapunov
        assert np.max(np.diff(v1)) < V1_INCREASE
        assert v1[-1] < v1[0]  # and it did decrease
        tau = traj.t / PARAMS.time_scale
        dissipated = cumulative_trapezoid(
            gains.kv * _z_along(traj, ctrl, speed_ref) ** 2, tau, initial=0.0
        )
        residual = v1 - v1[0] + dissipated
        assert np.max(np.abs(residual)) < V1_IDENTITY * max(1.0, v1[0])


def test_printed_law_lets_its_V1_increase():
    """The printed W leaves the residual a v W/(1+a)^2 in dV1/dtau: along a trajectory its
    V1 rises, by far more than the integration error of the corrected law."""
    ctrl = LFBController(
        PARAMS, LFBGains.paper_scaling(PARAMS, DESIGNED.k1, 5.0), variant="printed"
    )
    traj = simulate(
        params=PARAMS,
        controller=ctrl,
        initial_state=[0.0, 0.0, math.radians(40), 0.0],
        t_final=5.0,
        dt=1e-3,
    )
    assert np.max(np.diff(traj.lyapunov)) > 1e3 * V1_INCREASE


def test_lfb_stabilises_85_degrees_and_tracks_the_speed():
    """The paper's first experiment: from 85 degrees at rest, with a k1 that certifies it."""
    ctrl = LFBController(PARAMS, DESIGNED)
    state0 = [0.0, 0.0, math.radians(85.0), 0.0]
    assert ctrl.in_region(state0, 0.5)
    traj = simulate(
        params=PARAMS,
        controller=ctrl,
        initial_state=state0,
        t_final=100.0,
        dt=5e-3,
        speed_ref=0.5,
        record_every=20,
    )
    assert traj.status == SimStatus.COMPLETED
    assert np.max(np.abs(traj.theta)) < DESIGNED.theta_tilde
    assert abs(math.degrees(traj.theta[-1])) < CONVERGED_PITCH_DEG
    assert abs(traj.xdot[-1] - 0.5) < CONVERGED_SPEED
    assert np.max(np.diff(traj.lyapunov)) < V1_INCREASE


def test_every_tilt_below_the_certified_tilt_is_certified_from_rest():
    for k1 in [1.05, 3.0, 30.0, 205.5, 5000.0]:
        for kd in [0.01, 1.0, 100.0]:
            ctrl = LFBController(PARAMS, LFBGains(k1=k1, kd=kd, kv=1.0, kw=0.3))
            tt = ctrl.certified_tilt
            assert tt < ctrl.theta_tilde
            theta = np.linspace(-tt, tt, 401)[1:-1] * (1 - 1e-9)
            speed = 0.7
            states = np.column_stack(
                [np.zeros_like(theta), np.full_like(theta, speed), theta, np.zeros_like(theta)]
            )
            assert np.all(ctrl.in_region(states, speed_ref=speed))
            # and just beyond the certified tilt (where the guard stops the law) nothing is
            outside = states.copy()
            outside[:, 2] = np.where(theta >= 0, 1.0, -1.0) * (tt + 1e-6)
            assert not np.any(ctrl.in_region(outside, speed_ref=speed))


def test_printed_constants_certify_more_than_the_corrected_ones():
    ctrl = LFBController(PARAMS, DESIGNED)
    # the paper's constant kd (1 - cos theta_tilde) is larger than the corrected one by 1+a,
    # and by a little more since the corrected set ends where the guard starts
    g = ctrl.gains
    assert ctrl.omega1_level("printed") == pytest.approx(g.kd * (1 - math.cos(ctrl.theta_tilde)))
    assert ctrl.omega1_level("printed") > ctrl.omega1_level() * (1 + PARAMS.a)
    # a state with pitch rate: outside the corrected Omega_1, inside the printed one
    state = [0.0, 0.0, math.radians(40.0), 0.0]
    v1 = float(ctrl.lyapunov(state))
    rate = 0.0
    while float(ctrl.lyapunov([0.0, 0.0, math.radians(40.0), rate])) < ctrl.omega1_level():
        rate += 0.05
    probe = [0.0, 0.0, math.radians(40.0), rate]
    assert v1 < ctrl.omega1_level()
    assert not ctrl.in_region(probe) and ctrl.in_region(probe, constants="printed")
