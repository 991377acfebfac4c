"""The reaction plant's C twin (csrc/src/reaction.c, twr/twr_reaction.h) against the shared
vectors tests/vectors/reaction_*.txt, which the Python reference writes (tools/gen_vectors.py;
tests/test_vectors.py checks that a fresh regeneration does not drift). The C tests
(csrc/tests) read the same files."""

from __future__ import annotations

import math

import numpy as np
import pytest

from test_vectors import _generator, _setups, close
from tolerances import C_VS_PYTHON, SAME_FORMULA
from twr import LFBGains
from twr.controllers.lfb_reaction import LFBReactionController
from twr.sim.c import binding as cengine
from twr.sim.c import reaction as creaction

pytestmark = pytest.mark.skipif(not cengine.available(), reason="the C extension is not built")


def _controller(robot, setup) -> LFBReactionController:
    key, v = setup
    assert key == "lfbr"
    gains = LFBGains(k1=v[0], kd=v[1], kv=v[2], kw=v[3])
    return LFBReactionController(robot, gains, singular_guard=v[4])


def test_c_reaction_plant_matches_its_vectors():
    n = 0
    for robot, _, v in _setups("reaction_dynamics.txt"):
        state, torque, dt, cond = v[:4], v[4], v[5], v[-1]
        d = creaction.reaction_dynamics(robot, [state], torque)[0]
        x1 = creaction.reaction_rk4_step(robot, [state], torque, dt)[0]
        assert all(close(a, b, cond, C_VS_PYTHON) for a, b in zip(d, v[6:10], strict=True)), v
        assert all(close(a, b, cond, C_VS_PYTHON) for a, b in zip(x1, v[10:14], strict=True)), v
        n += 1
    assert n > 50


def test_c_reaction_law_matches_its_vectors():
    n = 0
    for robot, setup, v in _setups("reaction_lfb.txt"):
        ctrl = _controller(robot, setup)
        state, ref, cond = v[:4], v[4], v[-1]
        torque, status = creaction.reaction_control(ctrl, [state], ref)
        assert status[0] == int(v[6]), v
        assert close(torque[0], v[5], cond, C_VS_PYTHON), (v, torque[0])
        assert close(creaction.reaction_lfb_v1(ctrl, [state], ref)[0], v[7], cond, C_VS_PYTHON)
        assert creaction.reaction_lfb_in_region(ctrl, [state], ref)[0] == bool(v[8]), v
        n += 1
    assert n > 200


def test_reaction_vectors_cover_the_edge_cases():
    cases = [(s, v) for _, s, v in _setups("reaction_lfb.txt")]
    assert {int(v[6]) for _, v in cases} == {0, 1, 2}, "OK, SINGULAR and NONFINITE cases"
    assert {bool(v[8]) for _, v in cases} == {True, False}
    assert max(abs(v[2]) for _, v in cases if np.isfinite(v[2])) > math.pi, "large angles"
    robots = {r.l for r, _, _ in _setups("reaction_lfb.txt")}
    assert len(robots) == 2, "two robots (two values of r/l)"


def test_python_reference_reproduces_the_reaction_vectors_exactly():
    gen = _generator()
    for robot, setup, v in _setups("reaction_lfb.txt"):
        outs = gen.reaction_lfb_outputs(_controller(robot, setup), v[:4], v[4])
        assert outs[1] == int(v[6]) and outs[3] == bool(v[8])
        assert close(outs[0], v[5], v[-1], SAME_FORMULA)


def test_c_reaction_law_refuses_bad_gains_and_guards():
    from twr import preset

    p = preset("paper")
    ctrl = LFBReactionController(p, LFBGains(k1=1.05, kd=0.4, kv=1.3, kw=0.09))
    ctrl.singular_guard = 10.0  # past P(0): the C init refuses it
    with pytest.raises(ValueError, match="reaction LFB controller"):
        creaction.reaction_control(ctrl, [[0.0, 0.0, 0.1, 0.0]])
