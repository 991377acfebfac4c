"""The MPC entrants: the condensed QP is the horizon's cost, its unconstrained solution is the
discrete LQR's first move, the constrained one satisfies the box QP's optimality conditions,
the limit holds along a run, the nonlinear MPC agrees with the linear one near the upright,
and each solve is timed."""

import numpy as np
import pytest

from tolerances import NMPC_VS_LINEAR, OSQP_SOLUTION, QP_KKT, RICCATI_RESIDUAL
from twr.controllers.mpc_linear import LinearMPCController
from twr.controllers.mpc_nonlinear import NonlinearMPCController
from twr.controllers.receding_horizon import solve_timing
from twr.controllers.sampled import DEFAULT_CONTROL_PERIOD
from twr.design import lqr_default_weights
from twr.params import preset
from twr.plants.model import THETA
from twr.sim.simulate import simulate

CASES = [(robot, plant) for robot in ("paper", "hobby") for plant in ("paper", "reaction")]


def _mpc(robot, plant, **options):
    params = preset(robot)
    q, r = lqr_default_weights(params)
    return LinearMPCController(params, q, r, plant=plant, **options)


def _unconstrained_first_move(robot, plant, state):
    """|T| N m of the unconstrained MPC (the discrete LQR) at ``state``."""
    mpc = _mpc(robot, plant)
    return abs(float((mpc.K_dlqr @ state[1:])[0]))


def _rollout_cost(mpc, z0, moves):
    z, cost = z0, 0.0
    for u in moves:
        cost += z @ mpc.Q @ z + mpc.R[0, 0] * u * u
        z = mpc.Ad @ z + mpc.Bd[:, 0] * u
    return cost + z @ mpc.P @ z


def test_condensed_qp_is_the_horizon_cost():
    mpc = _mpc("paper", "reaction", horizon=8)
    rng = np.random.default_rng(11)
    z0, moves = rng.normal(size=3) * [0.1, 0.05, 0.2], rng.normal(size=8) * 10
    got = 0.5 * moves @ mpc.H @ moves + (mpc.F @ z0) @ moves
    want = _rollout_cost(mpc, z0, moves) - _rollout_cost(mpc, z0, np.zeros(8))
    assert got == pytest.approx(want, rel=1e-9)


@pytest.mark.parametrize(("robot", "plant"), CASES)
def test_unconstrained_first_move_is_the_discrete_lqr(robot, plant):
    mpc = _mpc(robot, plant)
    A, B, Q, R, P = mpc.Ad, mpc.Bd, mpc.Q, mpc.R, mpc.P
    residual = A.T @ P @ A - P - A.T @ P @ B @ np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A) + Q
    assert np.linalg.norm(residual) <= RICCATI_RESIDUAL * np.linalg.norm(P)
    for z0 in ([0.0, 0.1, 0.0], [0.3, -0.02, 0.4]):
        moves, solved = mpc.solve(np.array(z0))
        want = float(-(mpc.K_dlqr @ np.array(z0))[0])
        assert solved and moves[0] == pytest.approx(want, rel=OSQP_SOLUTION)


def test_constrained_moves_satisfy_the_box_qp_conditions():
    limit = 10.0
    mpc = _mpc("paper", "paper", torque_limit=limit)
    z0 = np.array([0.0, 0.15, 0.0])  # the unconstrained first move is about 66 N m
    moves, solved = mpc.solve(z0)
    assert solved and np.max(np.abs(moves)) <= limit * (1 + QP_KKT)
    grad = mpc.H @ moves + mpc.F @ z0
    scale = np.linalg.norm(mpc.H) * np.linalg.norm(moves) + np.linalg.norm(mpc.F @ z0)
    upper, lower = moves >= limit * (1 - QP_KKT), moves <= -limit * (1 - QP_KKT)
    inside = ~(upper | lower)
    assert upper[0]  # the limit is active
    assert np.all(np.abs(grad[inside]) <= QP_KKT * scale)
    assert np.all(grad[upper] <= QP_KKT * scale) and np.all(grad[lower] >= -QP_KKT * scale)


def test_linear_mpc_keeps_the_limit_and_balances_the_hobby_robot():
    start = np.array([0.0, 0.0, 0.1, 0.0])
    limit = 0.5 * _unconstrained_first_move("hobby", "reaction", start)
    mpc = _mpc("hobby", "reaction", torque_limit=limit)
    traj = simulate(
        params=preset("hobby"), controller=mpc, plant="reaction",
        initial_state=start, t_final=2.0, dt=DEFAULT_CONTROL_PERIOD,
        control_period=DEFAULT_CONTROL_PERIOD, engine="numpy",
    )  # fmt: skip
    assert traj.status == 0
    assert np.nanmax(np.abs(traj.torque)) == pytest.approx(limit, rel=QP_KKT)
    assert abs(traj.state[-1, THETA]) < 1e-3
    timing = mpc.solve_timing()
    # one solve per sample (and one at the upright for the integration check)
    assert timing["count"] == traj.t.size + 1 and 0 < timing["median_s"] <= timing["p99_s"]
    assert len(mpc.solve_cpu_times) == timing["count"] and timing["cpu_median_s"] > 0
    assert mpc.failures == 0 and mpc.describe()["solve_timing"] == timing


def test_solve_timing_of_no_solves_and_of_some():
    assert solve_timing([])["count"] == 0
    t = solve_timing([1e-3] * 90 + [1e-2] * 10)
    assert t["median_s"] == pytest.approx(1e-3) and t["p99_s"] == pytest.approx(1e-2)
    assert t["meets_200_hz"] is False  # the slowest tenth takes 10 ms, beyond a 5 ms sample
    assert solve_timing([1e-3] * 100)["meets_200_hz"] is True
    both = solve_timing([1e-2] * 10, [1e-3] * 10)  # waited for a core: CPU time fits
    assert both["meets_200_hz"] is False and both["cpu_meets_200_hz"] is True


def test_bad_mpc_options_are_one_line_errors():
    with pytest.raises(ValueError, match=r"horizon must be an integer in \[1, 200\]"):
        _mpc("paper", "paper", horizon=0)
    with pytest.raises(ValueError, match="torque_limit must be a finite number > 0 N m"):
        _mpc("paper", "paper", torque_limit=-1.0)
    with pytest.raises(ValueError, match=r"control_period must be in \(0, 1\] s"):
        _mpc("paper", "paper", period=2.0)


@pytest.mark.parametrize(("robot", "plant"), CASES)
def test_nonlinear_mpc_agrees_with_the_linear_one_near_the_upright(robot, plant):
    params = preset(robot)
    q, r = lqr_default_weights(params)
    nmpc = NonlinearMPCController(params, q, r, plant=plant)
    linear = LinearMPCController(params, q, r, plant=plant, horizon=nmpc.horizon)
    z0 = np.array([0.0, 1e-4, 0.0])
    w, solved = nmpc.solve(z0, np.zeros(nmpc._n_w))
    moves, _ = linear.solve(z0)
    assert solved
    assert w[3 * (nmpc.horizon + 1)] == pytest.approx(moves[0], rel=NMPC_VS_LINEAR)


def test_nonlinear_mpc_short_run_keeps_the_limit():
    params = preset("hobby")
    q, r = lqr_default_weights(params)
    limit = 0.5 * _unconstrained_first_move("hobby", "reaction", np.array([0.0, 0.0, 0.1, 0.0]))
    nmpc = NonlinearMPCController(params, q, r, plant="reaction", torque_limit=limit)
    traj = simulate(
        params=params, controller=nmpc, plant="reaction", initial_state=[0.0, 0.0, 0.1, 0.0],
        t_final=0.4, dt=DEFAULT_CONTROL_PERIOD, control_period=DEFAULT_CONTROL_PERIOD,
        engine="numpy",
    )  # fmt: skip
    assert traj.status == 0 and nmpc.failures == 0
    assert np.nanmax(np.abs(traj.torque)) <= limit * (1 + 1e-6)
    assert abs(traj.state[-1, THETA]) < 0.5 * 0.1  # on its way back within 0.4 s
    assert nmpc.solve_timing()["count"] == traj.t.size + 1


def test_both_mpcs_track_the_speed_reference():
    params = preset("paper")
    q, r = lqr_default_weights(params)
    for mpc in (
        LinearMPCController(params, q, r, plant="reaction"),
        NonlinearMPCController(params, q, r, plant="reaction", horizon=4),
    ):
        at_ref = mpc(np.array([[0.0, 0.5, 0.0, 0.0]]), 0.5).torque[0]
        behind = mpc(np.array([[0.0, 0.4, 0.0, 0.0]]), 0.5).torque[0]
        lagging = mpc(np.array([[0.0, 0.0, 0.0, 0.0]]), 0.1).torque[0]
        assert abs(at_ref) < 1e-6 * abs(behind)
        assert behind == pytest.approx(lagging, rel=NMPC_VS_LINEAR)  # same error, same move
