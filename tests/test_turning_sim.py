"""Simulation of the turning robot (twr.sim.turning): RK4 against DOP853, the step metrics
against the record and against contact_turning's own summary, and each way a run ends (a wheel
off the floor, a slip, a fall, a loop RK4 cannot integrate, the torque limit)."""

import math
import pathlib
import re

import numpy as np
import pytest

from tolerances import SAME_FORMULA, STEP_METRICS_RECORD, TURNING_RK4_VS_REFERENCE, V1_INCREASE
from twr import preset
from twr.analysis.turning_region import invariance_at, planar_boundary_starts
from twr.controllers.lqr_turning import LQRTurningController
from twr.design import lfb_turning, lqr_turning
from twr.hardware.contact_turning import contact_summary, liftoff_turn_rate
from twr.plants.turning import PSIDOT, THETA, V
from twr.sim.references import ConstantReference, ProfileReference
from twr.sim.turning import simulate_turning
from twr.sim.turning_loop import TurningLoop, TurningStatus

PAPER = preset("paper")
ROOT = pathlib.Path(__file__).resolve().parents[1]


def _start(pitch_deg, speed=0.0, yaw_rate=0.0):
    x = np.zeros(8)
    x[THETA], x[V], x[PSIDOT] = math.radians(pitch_deg), speed, yaw_rate
    return x


@pytest.fixture(scope="module", params=["lfb", "lqr"])
def both_engines(request):
    """One batch (10 and 25 degrees, turning at 1 rad/s, 0.5 m/s) on RK4 and on DOP853, 0.25 s."""
    law = lfb_turning(PAPER) if request.param == "lfb" else lqr_turning(PAPER)
    spec = TurningLoop(
        params=PAPER,
        controller=law,
        t_final=0.25,
        dt=1e-3,
        reference=ConstantReference(0.5, 1.0),
        record_every=25,
    )
    starts = np.array([_start(10.0), _start(-25.0, 0.3, -0.5)])
    return simulate_turning(spec, starts), simulate_turning(spec, starts, method="reference")


def test_rk4_agrees_with_dop853(both_engines):
    rk4, ref = both_engines
    np.testing.assert_array_equal(rk4.status, TurningStatus.COMPLETED)
    np.testing.assert_array_equal(ref.status, TurningStatus.COMPLETED)
    np.testing.assert_allclose(rk4.state, ref.state, atol=TURNING_RK4_VS_REFERENCE)
    scale = np.nanmax(np.abs(ref.torque))
    np.testing.assert_allclose(rk4.torque, ref.torque, atol=TURNING_RK4_VS_REFERENCE * scale)
    np.testing.assert_allclose(rk4.reference, ref.reference, rtol=0, atol=0)
    for key in (
        "peak_pitch_rad",
        "peak_torque_left_Nm",
        "peak_torque_right_Nm",
        "peak_friction_demand",
        "min_normal_force_N",
        "torque_energy_N2m2s",
    ):
        np.testing.assert_allclose(
            rk4.metrics[key], ref.metrics[key], rtol=TURNING_RK4_VS_REFERENCE
        )


def test_the_step_metrics_do_not_depend_on_the_record_and_match_contact_summary():
    law = lqr_turning(PAPER)
    runs = []
    for every in (1, 7):
        spec = TurningLoop(
            params=PAPER,
            controller=law,
            t_final=0.14,
            dt=1e-3,
            reference=ConstantReference(0.5, 1.5),
            record_every=every,
        )
        runs.append(simulate_turning(spec, _start(8.0)))
    full, sparse = runs
    for key, value in full.metrics.items():
        np.testing.assert_allclose(
            sparse.metrics[key], value, rtol=STEP_METRICS_RECORD, err_msg=key
        )
    # recorded at every step, the record gives the same peaks and contact figures
    m = full.metrics
    assert m["peak_pitch_rad"] == pytest.approx(np.max(np.abs(full.theta)), rel=SAME_FORMULA)
    assert m["peak_torque_left_Nm"] == pytest.approx(
        np.max(np.abs(full.torque[:, 0])), rel=SAME_FORMULA
    )
    contact = contact_summary(PAPER, full.t, full.state, full.torque[:, 0], full.torque[:, 1])
    assert m["min_normal_force_left_N"] == pytest.approx(
        contact["min_normal_force_left_N"], rel=SAME_FORMULA
    )
    assert m["peak_friction_demand"] == pytest.approx(
        contact["peak_friction_demand"], rel=SAME_FORMULA
    )
    assert m["peak_side_friction_demand"] == pytest.approx(
        contact["peak_side_friction_demand"], rel=SAME_FORMULA
    )
    assert not contact["lifted_off"] and math.isnan(m["liftoff_time_s"])


@pytest.mark.parametrize("method", ["rk4", "reference"])
def test_a_wheel_off_the_floor_or_slipping_ends_the_run_at_that_step(method):
    hobby = preset("hobby")
    law = lqr_turning(hobby)
    spin = 1.2 * liftoff_turn_rate(hobby, 1.0)  # the inner wheel is off the floor at once
    spec = TurningLoop(
        params=hobby, controller=law, t_final=0.05, dt=1e-3, reference=ConstantReference(1.0, 0.0)
    )
    run = simulate_turning(spec, _start(0.0, 1.0, spin), method=method)
    assert run.status == TurningStatus.LIFTED_OFF and run.end_time == 0.0
    assert run.metrics["liftoff_time_s"] == 0.0 and run.metrics["min_normal_force_N"] < 0.0
    # told to go on, the equations run to the horizon and the lift-off is only recorded
    onward = TurningLoop(
        params=hobby,
        controller=law,
        t_final=0.05,
        dt=1e-3,
        reference=ConstantReference(1.0, 0.0),
        end_at_contact_loss=False,
    )
    run = simulate_turning(onward, _start(0.0, 1.0, spin), method=method)
    assert run.status == TurningStatus.COMPLETED and run.metrics["liftoff_time_s"] == 0.0
    slippery = TurningLoop(
        params=PAPER, controller=lqr_turning(PAPER), t_final=0.05, dt=1e-3, mu=0.05
    )
    run = simulate_turning(slippery, _start(10.0), method=method)
    assert run.status == TurningStatus.SLIPPED and run.metrics["peak_friction_demand"] > 0.05
    assert run.metrics["slip_time_s"] == run.end_time < 0.05


def test_a_torque_limit_holds_each_wheel_and_a_weak_robot_falls():
    spec = TurningLoop(
        params=PAPER,
        controller=lqr_turning(PAPER),
        t_final=1.0,
        dt=5e-3,
        reference=ConstantReference(0.0, 0.5),
        torque_limit=2.0,
    )
    run = simulate_turning(spec, _start(20.0))
    assert run.status == TurningStatus.FELL and 0.0 < run.end_time < 1.0
    assert run.metrics["peak_torque_left_Nm"] <= 2.0 and run.metrics["peak_torque_right_Nm"] <= 2.0
    assert np.any(run.saturated)


def test_a_loop_rk4_cannot_integrate_is_numerical_and_not_run():
    stiff = LQRTurningController.lqr(PAPER, (1.0, 1e8, 1.0, 1.0), 1e-6)
    spec = TurningLoop(params=PAPER, controller=stiff, t_final=0.5, dt=0.01)
    run = simulate_turning(spec, _start(5.0))
    assert run.status == TurningStatus.NUMERICAL and run.end_time == 0.0
    assert "outside RK4's stability region" in run.message and "give dt <=" in run.message
    assert np.isnan(run.state[1:]).all()


def test_a_profile_is_interpolated_and_refused_where_it_lifts_a_wheel():
    profile = ProfileReference([0.0, 1.0, 3.0], [0.0, 1.0, 1.0], [0.0, 0.0, 2.0])
    assert (
        profile.at(0.5) == (0.5, 0.0)
        and profile.at(2.0) == (1.0, 1.0)
        and profile.at(9.0) == (1.0, 2.0)
    )
    profile.check(PAPER)
    limit = liftoff_turn_rate(PAPER, 1.0)  # |v psidot| at lift-off, m/s^2
    # speed up while the yaw rate comes down: both ends are fine, the middle of the ramp is not
    ramp = ProfileReference([0.0, 1.0], [0.0, 2.0], [2.1 * limit, 0.0])
    with pytest.raises(ValueError, match="points 1-2: at t = 0.5 s"):
        ramp.check(PAPER)
    with pytest.raises(ValueError, match="times must increase"):
        ProfileReference([0.0, 1.0, 1.0], [0, 0, 0], [0, 0, 0])
    with pytest.raises(ValueError, match="the first time must be 0"):
        ProfileReference([0.5], [0], [0])


def test_at_a_constant_yaw_rate_the_turning_lfbs_v1_never_rises_along_rk4():
    """The certificate of section 8 along the integration: V1 at the yaw rate may rise by RK4's
    local error only, from a start turning on the spot at 3 rad/s (and the start is certified)."""
    law = lfb_turning(PAPER, math.radians(70))
    spec = TurningLoop(params=PAPER, controller=law, t_final=0.15, dt=1e-3,
                       reference=ConstantReference(0.0, 3.0))  # fmt: skip
    start = _start(40.0, 0.2, 3.0)
    assert law.in_region(start, 0.0, 3.0)
    run = simulate_turning(spec, start)
    assert run.status == TurningStatus.COMPLETED
    assert run.metrics["lyapunov_max_ratio"] == 1.0
    assert run.metrics["lyapunov_max_rise"] < V1_INCREASE
    assert run.metrics["peak_pitch_rad"] < law.certified_tilt


def test_the_yaw_rate_where_docs_turning_says_the_planar_set_is_left():
    """Section 8's bracket for the paper's robot (the law designed for 70 degrees, its starts
    at rest on the planar set's boundary): not left at its lower end, left at its upper end,
    within the first 60 ms where it happens (tools/turning_invariance.py --bracket)."""
    text = re.sub(r"\s+", " ", (ROOT / "docs" / "turning.md").read_text())
    low, high = map(
        float, re.search(r"planar set is left between ([\d.]+) and ([\d.]+) rad/s", text).groups()
    )
    law = lfb_turning(PAPER, math.radians(70))
    start = planar_boundary_starts(law, 4)[:1]
    assert invariance_at(law, low, start, t_final=0.06)["max_planar_level_ratio"] <= 1.0
    assert invariance_at(law, high, start, t_final=0.06)["max_planar_level_ratio"] > 1.0
