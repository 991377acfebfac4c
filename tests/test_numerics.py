"""Integration that is unstable is not a fall (issue 21): the linearised loop's modes against
RK4's region of absolute stability before a run, the stiffness of each step during one, and
the status NUMERICAL that both report on every engine."""

import math

import numpy as np
import pytest

from tolerances import SAME_FORMULA
from twr import preset
from twr.design import lqr_family
from twr.design.matching import loop_settling_time
from twr.plants.model import linearise
from twr.sim.engines import libtwr, numpy_rk4
from twr.sim.loop import LoopSpec, SimStatus
from twr.sim.numerics import (
    RK4_REAL_LIMIT,
    closed_loop_jacobian,
    rk4_amplification,
    rk4_unstable_modes,
)
from twr.sim.simulate import simulate, simulate_substepped

PAPER = preset("paper")
#: A weight of PF's grid whose closed loop has a pole near -1840 /s: |lambda| dt = 3.7 at
#: 2 ms, beyond RK4's 2.785; it used to be reported as a fall from 85 degrees.
STIFF_LQR = lqr_family(PAPER, q_speed=1.0, q_rate=100.0, r=1e-5)
START = [0.0, 0.0, math.radians(85.0), 0.0]


def test_rk4_region_meets_the_axes_where_the_literature_says():
    assert rk4_amplification(-RK4_REAL_LIMIT) == pytest.approx(1.0, abs=1e-12)
    assert rk4_amplification(-RK4_REAL_LIMIT * 1.001) > 1.0 > rk4_amplification(-2.7)
    # on the imaginary axis the boundary is at 2 sqrt(2)
    assert rk4_amplification(2j * math.sqrt(2.0)) == pytest.approx(1.0, abs=1e-12)
    assert rk4_amplification(2.9j) > 1.0 > rk4_amplification(2.7j)


def test_the_jacobian_of_the_loop_is_a_minus_b_k():
    """Central differences of the engines' own dynamics and law against the linearisation
    A - B K of the LQR's design model (state x, xdot, theta, thetadot)."""
    spec = LoopSpec(params=PAPER, controller=STIFF_LQR, t_final=1.0, dt=0.002)
    A, B = linearise(PAPER, "paper")
    K = np.zeros(4)
    K[1:] = STIFF_LQR.K  # the LQR acts on (xdot - xdot_ref, theta, thetadot)
    expected = A - np.outer(B, K)
    jac = closed_loop_jacobian(spec, 1)[0]
    scale = np.max(np.abs(expected))
    assert np.max(np.abs(jac - expected)) < 1e-6 * scale
    fastest = np.max(np.abs(np.linalg.eigvals(expected)))
    assert 1800.0 < fastest < 1900.0


@pytest.mark.parametrize("engine", ["numpy", "c"])
def test_a_stiff_lqr_at_2_ms_is_numerical_not_a_fall(engine):
    traj = simulate(
        params=PAPER, controller=STIFF_LQR, initial_state=START, t_final=2.0, dt=0.002,
        engine=engine,
    )  # fmt: skip
    assert traj.status == SimStatus.NUMERICAL
    assert "unstable integration" in traj.message and "3.68" in traj.message
    check = rk4_unstable_modes(LoopSpec(params=PAPER, controller=STIFF_LQR, t_final=2, dt=2e-3), 1)
    assert check.unstable[0] and check.fastest[0] > RK4_REAL_LIMIT


def test_at_a_step_inside_the_region_the_same_lqr_settles():
    """At 0.5 ms (|lambda| dt = 0.92) the run completes and the loop settles: the 'fall' at
    2 ms was the integrator's."""
    traj = simulate(
        params=PAPER, controller=STIFF_LQR, initial_state=START, t_final=80.0, dt=5e-4,
        engine="c", record_every=20,
    )  # fmt: skip
    assert traj.status == SimStatus.COMPLETED
    assert math.isfinite(loop_settling_time(traj))
    sub = simulate_substepped(
        params=PAPER, controller=STIFF_LQR, initial_state=START, t_final=80.0, dt=0.002,
        engine="c", record_every=5,
    )  # fmt: skip
    assert sub.status == SimStatus.COMPLETED and sub.meta["substeps"] == 2
    assert sub.t[1] == pytest.approx(0.01, rel=SAME_FORMULA)  # the caller's record grid
    assert loop_settling_time(sub) == pytest.approx(loop_settling_time(traj), abs=0.02)


@pytest.mark.parametrize("run", [numpy_rk4.run, libtwr.run], ids=["numpy", "c"])
@pytest.mark.parametrize("period", [None, 0.002])
def test_a_run_that_blows_up_on_its_way_is_numerical_on_both_engines(run, period):
    """Past the check before the run (the engine called directly), the stiffness of the steps
    themselves tells the blow-up from a fall (the C engine's steps are recounted from its
    record at every step, the stages again in numpy)."""
    spec = LoopSpec(
        params=PAPER, controller=STIFF_LQR, t_final=2.0, dt=0.002, control_period=period
    )
    result = run(np.array([START, [0.0, 0.0, 0.01, 0.0]]), spec)
    if period is None:
        assert list(result.status) == [SimStatus.NUMERICAL, SimStatus.NUMERICAL]
    else:  # sampled at every step the loop is the plant's alone to RK4: a real fall
        assert SimStatus.NUMERICAL not in list(result.status)


@pytest.mark.parametrize("engine", ["numpy", "c"])
def test_a_real_fall_stays_a_fall(engine):
    """The baseline LQR with 5 N m of torque cannot hold 85 degrees: it falls, and neither
    check calls that numerical; a start it can hold completes."""
    traj = simulate(
        params=PAPER, controller=lqr_family(PAPER), initial_state=[START, [0, 0, 0.05, 0]],
        t_final=3.0, dt=0.002, torque_limit=5.0, engine=engine,
    )  # fmt: skip
    assert list(traj.status) == [SimStatus.FELL, SimStatus.COMPLETED]


def test_the_reference_integrator_is_not_checked():
    traj = simulate(
        params=PAPER, controller=STIFF_LQR, initial_state=START, t_final=0.05, dt=0.002,
        method="reference",
    )  # fmt: skip
    assert traj.status == SimStatus.COMPLETED
