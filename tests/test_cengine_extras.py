"""The metrics libtwr accumulates in its kernels beside the integrals and peaks (the controller's
V, the no-slip contact forces, the absolute speed band, the torque's variation) and its
stiffness count, against the numpy engine's StepAccumulator and StiffnessMonitor: one C run,
the same numbers, on both plants, the three laws, continuous and sampled control, with falls,
lift-offs, a numerical blow-up and the sampled loop with the hardware."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from tolerances import BLOW_UP_C_VS_PYTHON, C_VS_PYTHON
from twr import LFBController, LQRController, SimStatus, preset, simulate
from twr.controllers.lfb_reaction import LFBReactionController, design_lfb_reaction
from twr.design import design_lfb, lqr_family
from twr.sim.c import binding as cengine
from twr.sim.engines import libtwr, numpy_rk4
from twr.sim.loop import LoopSpec
from twr.sim.numerics import STIFF_STEPS
from twr.sim.stepmetrics import EXTRA_FIELDS, FIELDS

pytestmark = pytest.mark.skipif(not cengine.available(), reason="libtwr is not built")

P = preset("paper")
LFB = LFBController(P, design_lfb(P, math.radians(70)))
LAWS = {
    "lfb-paper": (LFB, "paper"),
    "lqr-paper": (LQRController.lqr(P), "paper"),
    "lfbr-reaction": (
        LFBReactionController(P, design_lfb_reaction(P, math.radians(89))),
        "reaction",
    ),
    "lqr-reaction": (LQRController.lqr(P, plant="reaction"), "reaction"),
    "lfb-reaction": (LFB, "reaction"),
}
#: From 10, 60 and 85 degrees, at rest and spun at 6 and 12 rad/s: members that settle, that
#: fall and whose wheels lift off (F_n <= 0 at a high pitch rate) on every law.
X0 = np.array([[0.0, 0.0, math.radians(d), w] for d in (10, 60, 85) for w in (0.0, 6.0, 12.0)])


def assert_same_metrics(a: dict, b: dict, v_start: np.ndarray, tol: float = C_VS_PYTHON) -> None:
    """Every field equal to ``tol`` relative to max(1, |value|), the same NaN and inf
    patterns; the rise of V (a difference of two values of V, which carries their rounding)
    to ``tol`` of the largest V."""
    assert set(a) == set(b) == set(FIELDS)
    for key in FIELDS:
        x, y = np.asarray(a[key], dtype=float), np.asarray(b[key], dtype=float)
        np.testing.assert_array_equal(np.isnan(x), np.isnan(y), err_msg=key)
        np.testing.assert_array_equal(np.isinf(x), np.isinf(y), err_msg=key)
        np.testing.assert_array_equal(x[np.isinf(x)], y[np.isinf(y)], err_msg=key)
        ok = np.isfinite(x)
        scale = np.maximum(1.0, np.abs(x[ok]))
        if key == "lyapunov_max_rise":
            scale = np.fmax(scale, np.abs(a["lyapunov_max_ratio"] * v_start)[ok])
        worst = np.max(np.abs(x[ok] - y[ok]) / scale, initial=0.0)
        assert worst <= tol, f"{key}: {worst:.3g}"


def run_both(controller, plant, x0=X0, **kw):
    args = dict(params=P, controller=controller, initial_state=x0, t_final=2.0, dt=1e-3,
                plant=plant, torque_limit=200.0, record_every=25) | kw  # fmt: skip
    a, b = (simulate(engine=e, **args) for e in ("numpy", "c"))
    assert a.meta["engine"] == "numpy" and b.meta["engine"] == "c"
    return a, b


@pytest.mark.parametrize("period", [None, 5e-3], ids=["continuous", "sampled"])
@pytest.mark.parametrize("law", list(LAWS))
def test_the_c_kernels_accumulate_the_extras_as_numpy_does(law, period):
    controller, plant = LAWS[law]
    a, b = run_both(controller, plant, control_period=period)
    np.testing.assert_array_equal(a.status, b.status)
    np.testing.assert_array_equal(a.end_time, b.end_time)
    # the batch has what the extras are for: members that settle, fall, and lift off
    assert {SimStatus.COMPLETED, SimStatus.FELL} <= set(a.status.tolist())
    assert np.isfinite(a.step_metrics["liftoff_time_s"]).any()
    assert np.isinf(a.step_metrics["peak_friction_demand"]).any()
    assert np.isfinite(a.step_metrics["lyapunov_max_ratio"]).any()
    assert_same_metrics(a.step_metrics, b.step_metrics, controller.lyapunov(X0, 0.0))


def test_an_lqr_without_its_cost_matrix_has_no_v_on_either_engine():
    """A placed gain has no Riccati P: its V is undefined (NaN), the other extras are not."""
    placed = LQRController(P, K=LQRController.lqr(P).K)
    assert placed.P is None
    a, b = run_both(placed, "paper")
    for m in (a.step_metrics, b.step_metrics):
        assert np.isnan(m["lyapunov_max_ratio"]).all() and np.isnan(m["lyapunov_max_rise"]).all()
        assert np.isfinite(m["min_normal_force_N"]).all()
    assert_same_metrics(a.step_metrics, b.step_metrics, np.full(len(X0), np.nan))


def test_a_numerical_blow_up_is_counted_in_the_kernel():
    """Issue 21's LQR (a closed-loop pole near -1840 /s, |lambda| dt = 3.7 at 2 ms) called past
    the check before the run: the C kernel's own stiffness count ends both members NUMERICAL
    where numpy's does, with the same extras to BLOW_UP_C_VS_PYTHON; sampled at every step the
    loop is the plant's alone to RK4, and both fall for real (fewer stiff steps than
    STIFF_STEPS; that unstable discrete loop puts the two engines' falls a step apart on the
    main branch too, so only the statuses are compared)."""
    stiff = lqr_family(P, q_speed=1.0, q_rate=100.0, r=1e-5)
    x0 = np.array([[0.0, 0.0, math.radians(85.0), 0.0], [0.0, 0.0, 0.01, 0.0]])
    spec = LoopSpec(params=P, controller=stiff, t_final=2.0, dt=0.002)
    a, b = numpy_rk4.run(x0, spec), libtwr.run(x0, spec)
    assert a.status.tolist() == b.status.tolist() == [SimStatus.NUMERICAL] * 2
    np.testing.assert_array_equal(a.end_time, b.end_time)
    assert_same_metrics(a.metrics, b.metrics, stiff.lyapunov(x0, 0.0), BLOW_UP_C_VS_PYTHON)
    assert np.all(_stiff_counts(x0, spec) >= STIFF_STEPS)
    held = replace(spec, control_period=0.002)
    a, b = numpy_rk4.run(x0, held), libtwr.run(x0, held)
    assert a.status.tolist() == b.status.tolist() == [SimStatus.FELL] * 2
    assert np.all(_stiff_counts(x0, held) < STIFF_STEPS)


def _stiff_counts(x0, spec) -> np.ndarray:
    """The kernel's TWR_METRIC_STIFF_STEPS column of one call."""
    lib, ffi = cengine.lib, cengine.ffi
    cfg = cengine._config(spec.dt, spec.n_steps, spec.speed_ref, spec.torque_limit,
                          spec.hold_steps, spec.n_steps, spec.fall_angle, spec.plant)  # fmt: skip
    arrays = {"metrics": np.empty((len(x0), int(lib.TWR_N_METRICS)))}
    cengine._run(np.ascontiguousarray(x0), cfg, spec.params, spec.controller, spec.speed_ref,
                 1, False, arrays)  # fmt: skip
    assert ffi is not None and int(lib.TWR_METRIC_STIFF_STEPS) == len(FIELDS)
    return arrays["metrics"][:, lib.TWR_METRIC_STIFF_STEPS]


def test_the_metric_columns_are_the_fields_in_order():
    lib = cengine.lib
    names = {
        "lyapunov_max_ratio": "LYAPUNOV_MAX_RATIO",
        "lyapunov_max_rise": "LYAPUNOV_MAX_RISE",
        "peak_friction_demand": "PEAK_FRICTION",
        "min_normal_force_N": "MIN_NORMAL",
        "liftoff_time_s": "LIFTOFF",
        "settling_time_speed_abs_s": "SETTLING_SPEED_ABS",
        "torque_total_variation_Nm": "TORQUE_VARIATION",
    }
    assert [getattr(lib, f"TWR_METRIC_{names[k]}") for k in EXTRA_FIELDS] == [
        FIELDS.index(k) for k in EXTRA_FIELDS
    ]
    assert lib.TWR_N_METRICS == len(FIELDS) + 1


def test_the_c_v_is_the_python_v_of_each_law():
    """twr_controller_lyapunov, what the kernels observe, against each controller's own V."""
    rng = np.random.default_rng(5)
    states = rng.normal(size=(40, 4)) * [0.5, 1.0, 0.6, 2.0]
    lib, ffi = cengine.lib, cengine.ffi
    for law, (controller, _) in LAWS.items():
        ctrl = cengine.c_controller(controller)
        got = [lib.twr_controller_lyapunov(ctrl, ffi.new("twr_real[4]", s.tolist()), 0.3)
               for s in states]  # fmt: skip
        want = controller.lyapunov(states, 0.3)
        np.testing.assert_allclose(got, want, rtol=C_VS_PYTHON, atol=0, err_msg=law)


def test_the_sampled_loop_with_the_hardware_accumulates_the_extras_as_numpy_does():
    """twr_rollout_sensed with DC motors, whose torque (not the voltage held) the extras
    count: starts that settle at the supply's limit and one that falls (tests/test_csensed.py
    compares the noisy, delayed and estimated loops' metrics, these included)."""
    from twr.hardware.motor import PRESET_MOTORS

    hobby = preset("hobby")
    controller = LFBController(hobby, design_lfb(hobby, math.radians(60.0)))
    x0 = np.array([[0.0, 0.0, math.radians(d), 0.0] for d in (5.0, 20.0, 35.0, 70.0)])
    args = dict(params=hobby, controller=controller, initial_state=x0, t_final=2.0, dt=1e-3,
                control_period=5e-3, motor=PRESET_MOTORS["hobby"], record_every=20)  # fmt: skip
    a, b = (simulate(engine=e, **args) for e in ("numpy", "c"))
    np.testing.assert_array_equal(a.status, b.status)
    assert {SimStatus.COMPLETED, SimStatus.FELL} <= set(a.status.tolist())
    assert_same_metrics(a.step_metrics, b.step_metrics, controller.lyapunov(x0, 0.0))


def test_the_c_engine_runs_each_rollout_once(monkeypatch):
    """libtwr.run makes one rollout at the spec's own recording interval: no second run at
    every step for the extras (the memory of a full record is not needed)."""
    calls = []
    real = cengine.rk4_batch
    monkeypatch.setattr(cengine, "rk4_batch", lambda *a, **k: calls.append(a[3]) or real(*a, **k))
    spec = LoopSpec(params=P, controller=LFB, t_final=1.0, dt=1e-3, record_every=50)
    result = libtwr.run(X0, spec)
    assert calls == [50]
    assert result.states.shape[1] == spec.n_records == 21
    assert set(result.metrics) == set(FIELDS)
    assert np.isfinite(result.metrics["min_normal_force_N"]).all()
