"""Every entry point into libtwr checks what it hands to C: shape, dtype, contiguity and the
scalars' finiteness. C reads N x 4 doubles from a pointer, so an unchecked array would read
out of bounds (a crash of the interpreter) or return garbage."""

from __future__ import annotations

import math

import numpy as np
import pytest

from twr import LFBController, LQRController, preset
from twr.design import paper_scaling_gains
from twr.sim.c import binding as cengine

pytestmark = pytest.mark.skipif(not cengine.available(), reason="the C extension is not built")

P = preset("paper")
LFB = LFBController(P, paper_scaling_gains(P, None))
LQR = LQRController.lqr(P)

BAD_STATES = [
    (np.zeros((3_000_000, 1)), "shape"),  # once read 12e6 doubles out of a 3e6 buffer
    (np.zeros((2, 2)), "shape"),  # once returned garbage
    (np.zeros((0, 4)), "shape"),
    (np.zeros((2, 4, 1)), "shape"),
    (np.zeros(3), "shape"),
    (np.array([["a", "b", "c", "d"]]), "real numbers"),
    (np.zeros((1, 4), dtype=complex), "real numbers"),
    (np.zeros((1, 4), dtype=bool), "real numbers"),
]


def _rollout(x0):
    return cengine.rollout_final(x0, params=P, controller=LFB, t_final=0.01, dt=1e-3)


def _batch(x0):
    return cengine.rk4_batch(
        x0, 1e-3, 10, 1, params=P, controller=LQR, speed_ref=0.0, torque_limit=None,
        hold_steps=None, fall_angle=math.pi / 2,
    )  # fmt: skip


ENTRY_POINTS = {
    "rollout_final": _rollout,
    "rk4_batch": _batch,
    "control": lambda x: cengine.control(LFB, x),
    "lfb_v": lambda x: cengine.lfb_v(LFB, x),
    "lfb_v1": lambda x: cengine.lfb_v1(LFB, x),
    "lfb_in_region": lambda x: cengine.lfb_in_region(LFB, x),
    "dynamics": lambda x: cengine.dynamics(P, x, 0.0),
    "rk4_step": lambda x: cengine.rk4_step(P, x, 0.0, 1e-3),
}


@pytest.mark.parametrize("entry", sorted(ENTRY_POINTS))
@pytest.mark.parametrize(("states", "words"), BAD_STATES, ids=lambda v: getattr(v, "shape", v))
def test_every_entry_point_refuses_a_bad_state_array(entry, states, words):
    with pytest.raises(ValueError, match=words):
        ENTRY_POINTS[entry](states)


@pytest.mark.parametrize("entry", sorted(ENTRY_POINTS))
def test_a_strided_integer_view_gives_the_same_result_as_a_contiguous_copy(entry):
    base = (np.arange(24, dtype=np.int64).reshape(6, 4) % 3 - 1)[::2]  # a strided view, ints
    assert not base.flags.c_contiguous
    got = ENTRY_POINTS[entry](base)
    want = ENTRY_POINTS[entry](np.ascontiguousarray(base, dtype=float))
    got, want = (r if isinstance(r, tuple) else (r,) for r in (got, want))
    for a, b in zip(got, want, strict=True):
        if isinstance(a, dict):  # rk4_batch's step metrics: name -> (N,) array
            assert a.keys() == b.keys()
            for key in a:
                np.testing.assert_array_equal(a[key], b[key], err_msg=key)
        else:
            np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        (dict(dt=math.nan), "dt"),
        (dict(dt=True), "dt"),
        (dict(dt=-1e-3), "dt"),
        (dict(t_final=math.inf), "t_final"),
        (dict(speed_ref=math.nan), "speed_ref"),
        (dict(torque_limit=0.0), "torque_limit"),
        (dict(control_period="x"), "control_period"),
        (dict(fall_angle=math.inf), "fall_angle"),
    ],
)
def test_rollout_scalars_are_finite_numbers(kwargs, name):
    args = dict(params=P, controller=LFB, t_final=0.01, dt=1e-3) | kwargs
    with pytest.raises(ValueError, match=name):
        cengine.rollout_final(np.zeros((1, 4)), **args)


def test_torques_of_the_wrong_length_are_refused():
    with pytest.raises(ValueError, match="torques"):
        cengine.dynamics(P, np.zeros((3, 4)), [0.0, 1.0])
