"""The C engine of simulate (libtwr through cffi) against the numpy reference: whole
trajectories, statuses, end times, NaN patterns and saturation flags agree."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tolerances import C_VS_PYTHON, FAST_KERNEL
from twr import LFBController, LFBGains, LQRController, SimStatus, preset, simulate
from twr.controllers import ControlOutput
from twr.controllers.lfb_reaction import LFBReactionController, design_lfb_reaction
from twr.design import paper_scaling_gains
from twr.sim.c import binding as cengine

P = preset("paper")
LFB = LFBController(P, paper_scaling_gains(P, None))
LQR = LQRController.lqr(P)


def grid(n_theta=9, n_rate=3, theta_max=85.0):
    """Initial states of the region-of-attraction workload (from rest in x and xdot)."""
    th, td = np.meshgrid(
        np.radians(np.linspace(-theta_max, theta_max, n_theta)), np.linspace(-2.0, 2.0, n_rate)
    )
    return np.column_stack([np.zeros(th.size), np.zeros(th.size), th.ravel(), td.ravel()])


def assert_same(a, b, members=None):
    """Equal statuses, end times, NaN patterns and flags; states and torques to
    C_VS_PYTHON relative to max(1, |value|) on the selected members."""
    np.testing.assert_array_equal(a.status, b.status)
    np.testing.assert_array_equal(a.end_time, b.end_time)
    np.testing.assert_array_equal(np.isnan(a.state), np.isnan(b.state))
    np.testing.assert_array_equal(np.isnan(a.torque), np.isnan(b.torque))
    np.testing.assert_array_equal(a.saturated, b.saturated)
    m = slice(None) if members is None else members
    for x, y in (
        (a.state[m], b.state[m]),
        (a.torque[m], b.torque[m]),
        (a.lyapunov[m], b.lyapunov[m]),
    ):
        ok = np.isnan(x) | (np.abs(x - y) <= C_VS_PYTHON * np.maximum(1.0, np.abs(x)))
        assert ok.all(), f"max deviation {np.nanmax(np.abs(x - y) / np.maximum(1, np.abs(x)))}"


def run_both(controller, x0, **kw):
    a = simulate(params=P, controller=controller, initial_state=x0, engine="numpy", **kw)
    b = simulate(params=P, controller=controller, initial_state=x0, engine="c", **kw)
    assert a.meta["engine"] == "numpy" and b.meta["engine"] == "c"
    return a, b


@pytest.mark.parametrize("controller", [LFB, LQR], ids=["lfb", "lqr"])
def test_torque_limited_grid_agrees(controller):
    a, b = run_both(controller, grid(), t_final=2.0, torque_limit=150.0)
    assert a.saturated.any() and set(a.status) >= {SimStatus.COMPLETED, SimStatus.FELL}
    assert_same(a, b)


@pytest.mark.parametrize("controller", [LFB, LQR], ids=["lfb", "lqr"])
def test_unlimited_grid_agrees_on_the_converging_members(controller):
    # Members that fall with unlimited torque reach 1e7 N m and more: there the loop
    # amplifies ulps beyond C_VS_PYTHON, so values are compared where the loop converges.
    a, b = run_both(controller, grid(), t_final=2.0)
    done = a.status == SimStatus.COMPLETED
    assert done.sum() >= 10
    assert_same(a, b, members=done)


def test_sampled_control_decimated_output_and_speed_reference_agree():
    x0 = grid(7, 3, 60.0)
    for controller in (LFB, LQR):
        a, b = run_both(
            controller,
            x0,
            t_final=1.5,
            torque_limit=200.0,
            control_period=4e-3,
            record_every=7,
            speed_ref=0.3,
        )
        assert_same(a, b)


def test_printed_variant_position_feedback_and_edge_starts_agree():
    printed = LFBController(P, paper_scaling_gains(P, None), variant="printed")
    lqr_x = LQRController.lqr(P, q=(1.0, 1.0, 10.0, 1.0), r=1e-3, include_position=True)
    x0 = np.array(
        [
            [0.0, 0.0, 0.3, 0.0],
            [0.0, 0.0, 1.6, 0.0],
            [np.nan, 0, 0, 0],
            [0.0, 0.0, LFB.theta_tilde, 0.0],
            [0.1, 0.2, -0.5, 1.0],
        ]
    )
    for controller in (printed, lqr_x):
        a, b = run_both(controller, x0, t_final=1.0, torque_limit=300.0)
        assert_same(a, b)
    a, b = run_both(LFB, x0, t_final=0.5, torque_limit=300.0)
    assert list(a.status[1:4]) == [SimStatus.FELL, SimStatus.NONFINITE, SimStatus.SINGULAR]
    assert_same(a, b)


#: Keywords of cengine.rk4_batch for an unlimited, continuous run of the LFB.
BATCH = dict(
    params=P,
    controller=LFB,
    speed_ref=0.0,
    torque_limit=None,
    hold_steps=None,
    fall_angle=math.pi / 2,
)


def test_threads_and_the_scalar_loop_give_identical_results():
    x0 = grid(11, 5)
    kw = BATCH
    one = cengine.rk4_batch(x0, 1e-3, 800, 4, threads=1, **kw)
    for other in (
        cengine.rk4_batch(x0, 1e-3, 800, 4, threads=2, **kw),
        cengine.rk4_batch(x0, 1e-3, 800, 4, scalar=True, **kw),
    ):
        for u, v in zip(one[:-1], other[:-1], strict=True):
            np.testing.assert_array_equal(u, v)
        for key, u in one[-1].items():  # the step-accumulated metrics
            np.testing.assert_array_equal(u, other[-1][key], err_msg=key)


def test_rollout_final_matches_the_full_rollout():
    x0 = grid()
    traj = simulate(params=P, controller=LFB, initial_state=x0, t_final=1.0, torque_limit=150.0)
    status, end_time, final = cengine.rollout_final(
        x0, params=P, controller=LFB, t_final=1.0, torque_limit=150.0, threads=2
    )
    np.testing.assert_array_equal(status, traj.status)
    np.testing.assert_array_equal(end_time, traj.end_time)
    idx = np.rint(end_time / 1e-3).astype(int)
    np.testing.assert_array_equal(final, traj.state[np.arange(len(x0)), idx])


class Doubled:
    """A controller the C engine does not implement."""

    name = "doubled LQR"

    def __call__(self, state, speed_ref=0.0):
        out = LQR(state, speed_ref)
        return ControlOutput(torque=2 * out.torque, status=out.status)

    def lyapunov(self, state, speed_ref=0.0):
        return LQR.lyapunov(state, speed_ref)


def test_engine_selection():
    x0 = [0.0, 0.0, 0.1, 0.0]
    assert simulate(params=P, controller=LFB, initial_state=x0, t_final=0.01).meta["engine"] == "c"
    auto = simulate(params=P, controller=Doubled(), initial_state=x0, t_final=0.01)
    assert auto.meta["engine"] == "numpy"
    with pytest.raises(ValueError, match="engine='c' implements LFBController, LQRController"):
        simulate(params=P, controller=Doubled(), initial_state=x0, t_final=0.01, engine="c")
    with pytest.raises(ValueError, match="engine must be one of"):
        simulate(params=P, controller=LFB, initial_state=x0, t_final=0.01, engine="fortran")
    with pytest.raises(ValueError, match="threads must be"):
        simulate(params=P, controller=LFB, initial_state=x0, t_final=0.01, threads=0)


def test_c_guard_and_variant_follow_the_controller():
    gains = LFBGains(k1=4.0, kd=2.0, kv=1.0, kw=0.5)
    wide = LFBController(P, gains, singular_guard=0.5)
    c = math.sqrt((1 - 0.4) / 4.0)  # |1 - k1 c^2| = 0.4 < 0.5: singular for this guard
    torque, status = cengine.control(wide, [[0.0, 0.0, math.acos(c), 0.0]])
    assert status[0] == 1 and torque[0] == 0.0
    assert wide([0.0, 0.0, math.acos(c), 0.0]).status == 1


def test_fast_kernel_agrees_with_the_numpy_reference_on_converging_members():
    # Well-conditioned members (those that converge) to FAST_KERNEL; statuses and end times
    # of every member, under continuous and sampled control with a torque limit.
    x0 = grid(11, 5)
    for controller, hold in ((LFB, None), (LQR, None), (LFB, 4)):
        ref = simulate(
            params=P,
            controller=controller,
            initial_state=x0,
            t_final=0.6,
            engine="numpy",
            speed_ref=0.1,
            torque_limit=150.0,
            control_period=None if hold is None else hold * 1e-3,
            record_every=3,
        )
        kw = dict(speed_ref=0.1, torque_limit=150.0, hold_steps=hold, fall_angle=math.pi / 2)
        _, state, torque, saturated, status, end_time, metrics = cengine.rk4_batch(
            x0, 1e-3, 600, 3, params=P, controller=controller, kernel="fast", **kw
        )
        assert metrics is None  # the fast kernel accumulates no step metrics
        np.testing.assert_array_equal(status, ref.status)
        np.testing.assert_array_equal(end_time, ref.end_time)
        done = ref.status == SimStatus.COMPLETED
        assert done.sum() >= 10
        for a, b in ((state, ref.state), (torque, ref.torque)):
            a, b = a[done], b[done]
            assert np.all(np.abs(a - b) <= FAST_KERNEL * np.maximum(1.0, np.abs(b)))
        np.testing.assert_array_equal(saturated[done], ref.saturated[done])


def test_fast_kernel_is_identical_over_threads_and_rejects_unknown_kernels():
    x0 = grid(11, 5)
    kw = dict(params=P, controller=LFB, t_final=0.8, kernel="fast")
    one = cengine.rollout_final(x0, threads=1, **kw)
    two = cengine.rollout_final(x0, threads=2, **kw)
    for u, v in zip(one, two, strict=True):
        np.testing.assert_array_equal(u, v)
    with pytest.raises(ValueError, match="kernel must be one of"):
        cengine.rollout_final(x0, params=P, controller=LFB, t_final=0.1, kernel="quick")


@pytest.mark.parametrize("fall_angle", [math.pi / 2, 2.35, 2.36, 3.0])
def test_fast_kernel_agrees_with_the_exact_one_for_any_fall_angle(fall_angle):
    # Up to a fall angle of 2.35 rad the step's end takes a sin/cos for |theta| < 3 pi / 4;
    # beyond it the general one. Members that pass pi/2 (and fall or go singular) included.
    x0 = grid(11, 5) * np.array([1.0, 1.0, 1.3, 3.0])
    kw = dict(params=P, controller=LQR, t_final=0.8, fall_angle=fall_angle)
    status, end, final = cengine.rollout_final(x0, kernel="fast", **kw)
    status_e, end_e, final_e = cengine.rollout_final(x0, kernel="exact", **kw)
    np.testing.assert_array_equal(status, status_e)
    np.testing.assert_array_equal(end, end_e)
    assert np.all(np.abs(final - final_e) <= FAST_KERNEL * np.maximum(1.0, np.abs(final_e)))


# The reaction plant: the re-derived law, the paper's law (the mismatch of experiment M) and an
# LQR designed on that plant, on both engines.
REACTION_LFB = LFBReactionController(P, design_lfb_reaction(P, math.radians(89.0)))
REACTION_LQR = LQRController.lqr(P, plant="reaction")


@pytest.mark.parametrize(
    "controller", [REACTION_LFB, LFB, REACTION_LQR], ids=["own-lfb", "paper-lfb", "lqr"]
)
@pytest.mark.parametrize("sampled", [False, True], ids=["continuous", "sampled"])
def test_reaction_plant_agrees_with_the_numpy_reference(controller, sampled):
    kw = dict(t_final=1.5, torque_limit=150.0, record_every=3, speed_ref=0.2, plant="reaction")
    if sampled:
        kw["control_period"] = 5e-3
    a, b = run_both(controller, grid(9, 3, 80.0), **kw)
    assert a.meta["plant"] == b.meta["plant"] == "reaction"
    assert a.saturated.any() and (a.status == SimStatus.COMPLETED).sum() >= 5
    assert_same(a, b)
    for key, u in a.step_metrics.items():
        v = b.step_metrics[key]
        # the friction demand is inf once the wheels lift off, on both engines alike
        with np.errstate(invalid="ignore"):
            close = np.abs(u - v) <= C_VS_PYTHON * np.maximum(1.0, np.abs(u))
        ok = np.isnan(u) | (np.isinf(u) & (u == v)) | close
        assert ok.all() and (np.isnan(u) == np.isnan(v)).all(), key
    # the plant matters: the same law on the paper's plant ends elsewhere
    paper = simulate(
        params=P,
        controller=controller,
        initial_state=grid(9, 3, 80.0),
        engine="c",
        **{**kw, "plant": "paper"},
    )
    assert np.nanmax(np.abs(paper.state - b.state)) > 1e-3


@pytest.mark.parametrize(
    "controller", [REACTION_LFB, LFB, REACTION_LQR], ids=["own-lfb", "paper-lfb", "lqr"]
)
@pytest.mark.parametrize("hold", [None, 5], ids=["continuous", "sampled"])
def test_the_fast_kernel_runs_the_reaction_plant_as_the_exact_one_and_numpy(controller, hold):
    """The fast kernel's reaction plant (and the re-derived law folded into it) agrees with
    the exact kernel and the numpy reference to FAST_KERNEL on the converging members, with
    every member's status and end time; it is its own arithmetic, not the exact kernel's."""
    x0 = grid(11, 5)
    kw = dict(params=P, controller=controller, speed_ref=0.1, torque_limit=150.0)
    ref = simulate(
        initial_state=x0,
        t_final=0.6,
        engine="numpy",
        plant="reaction",
        control_period=None if hold is None else hold * 1e-3,
        record_every=3,
        **kw,
    )
    runs = {}
    for kernel in ("fast", "exact"):
        runs[kernel] = cengine.rk4_batch(
            x0,
            1e-3,
            600,
            3,
            kernel=kernel,
            hold_steps=hold,
            fall_angle=math.pi / 2,
            plant="reaction",
            **kw,
        )
    done = ref.status == SimStatus.COMPLETED
    assert done.sum() >= 10
    for kernel, (_, state, torque, saturated, status, end_time, _) in runs.items():
        np.testing.assert_array_equal(status, ref.status, err_msg=kernel)
        np.testing.assert_array_equal(end_time, ref.end_time, err_msg=kernel)
        for a, b in ((state, ref.state), (torque, ref.torque)):
            a, b = a[done], b[done]
            assert np.all(np.abs(a - b) <= FAST_KERNEL * np.maximum(1.0, np.abs(b))), kernel
        np.testing.assert_array_equal(saturated[done], ref.saturated[done])
    assert not np.array_equal(runs["fast"][1][done], runs["exact"][1][done])


def test_unknown_plant_of_the_binding_is_named():
    with pytest.raises(ValueError, match="plant must be one of"):
        cengine.rollout_final(grid(3, 1), params=P, controller=LFB, t_final=0.1, plant="moon")
