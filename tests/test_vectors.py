"""The shared test vectors (tests/vectors): the Python reference still produces them (a
fresh regeneration does not drift), and the C library, through its binding, matches them.
The C tests (csrc/tests) read the same files."""

from __future__ import annotations

import importlib.util
import math
from pathlib import Path

import numpy as np
import pytest

from tolerances import C_VS_PYTHON, SAME_FORMULA
from twr import LFBController, LFBGains, LQRController, RobotParams
from twr.sim.c import binding as cengine

ROOT = Path(__file__).resolve().parents[1]
VECTORS = ROOT / "tests" / "vectors"
FILES = (
    "lfb.txt",
    "lqr.txt",
    "dynamics.txt",
    "rollout.txt",
    "reaction_dynamics.txt",
    "reaction_lfb.txt",
    "reaction_rollout.txt",
    "sensed_rollout.txt",
    "metrics_rollout.txt",
)


def _generator():
    spec = importlib.util.spec_from_file_location("gen_vectors", ROOT / "tools" / "gen_vectors.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


#: Cases whose condition estimate is infinite (the LFB at its singularity, a blown-up state):
#: the relative test would pass anything there, so their torque (0 by the status rule) and
#: status are checked exactly and V1 at condition 1; this many are in lfb.txt.
INFINITE_CONDITION_CASES = 3

#: Records each file holds: a loop over fewer checks less than it claims.
RECORDS = {
    "lfb.txt": 264,
    "lqr.txt": 94,
    "dynamics.txt": 82,
    "rollout.txt": 105,
    "reaction_dynamics.txt": 82,
    "reaction_lfb.txt": 276,
    "reaction_rollout.txt": 126,
    "sensed_rollout.txt": 18,
    "metrics_rollout.txt": 74,
}


GEN = _generator()
parse, close = GEN.parse, GEN.close


@pytest.fixture(scope="module")
def fresh():
    return GEN.build()


@pytest.mark.parametrize("name", FILES)
def test_fresh_regeneration_does_not_drift(name, fresh):
    """The committed file is the reference's output: bit for bit where a case's condition is
    unbounded, LAPACK's records (gains, Kalman designs) to their tolerance, the rest to
    SAME_FORMULA scaled by each case's condition (tools/gen_vectors.py ``drift``)."""
    committed = (VECTORS / name).read_text()
    assert GEN.drift(name, committed, fresh[name]) == []
    records = parse(committed)
    assert sum(k == "case" for k, _ in records) == RECORDS[name]
    unbounded = sum(k == "case" and not math.isfinite(v[-1]) for k, v in records)
    if not name.endswith("rollout.txt"):
        assert unbounded == (INFINITE_CONDITION_CASES if name == "lfb.txt" else 0)


def test_a_drifted_lapack_record_is_reported(fresh):
    """A Kalman gain moved by a hundred times its tolerance is drift; by a tenth of it, not."""
    from tolerances import KALMAN_REGENERATION

    def moved(factor):
        lines = fresh["sensed_rollout.txt"].splitlines()
        i = next(i for i, line in enumerate(lines) if line.startswith("kalK "))
        values = [float(v) for v in lines[i].split()[1:]]
        values[0] += factor * KALMAN_REGENERATION * max(abs(v) for v in values)
        lines[i] = "kalK " + " ".join(repr(v) for v in values)
        return "\n".join(lines) + "\n"

    assert GEN.drift("sensed_rollout.txt", moved(100.0), fresh["sensed_rollout.txt"])
    assert not GEN.drift("sensed_rollout.txt", moved(0.1), fresh["sensed_rollout.txt"])


def _setups(name):
    """Yield (robot, setup record, case values) of a vector file."""
    robot = setup = None
    for key, values in parse((VECTORS / name).read_text()):
        if key == "robot":
            robot = RobotParams(*values)
        elif key == "case":
            yield robot, setup, values
        else:
            setup = (key, values)


def _controller(robot, setup):
    key, v = setup
    if key == "lfb":
        gains = LFBGains(k1=v[0], kd=v[1], kv=v[2], kw=v[3])
        return LFBController(
            robot, gains, variant=("corrected", "printed")[int(v[4])], singular_guard=v[5]
        )
    include_position = bool(v[4])
    return LQRController(
        robot, v[:4] if include_position else v[:3], include_position=include_position
    )


def test_c_laws_match_the_lfb_and_lqr_vectors():
    checked = unbounded = 0
    for name in ("lfb.txt", "lqr.txt"):
        for robot, setup, v in _setups(name):
            ctrl = _controller(robot, setup)
            state, ref, cond = v[:4], v[4], v[-1]
            torque, status = cengine.control(ctrl, [state], ref)
            assert status[0] == int(v[6]), (name, v)
            if not math.isfinite(cond):  # torque exactly (0: the status is not OK), V1 at 1
                unbounded += 1
                assert status[0] != 0 and torque[0] == v[5] == 0.0, (name, v, torque[0])
                cond = 1.0
            else:
                assert close(torque[0], v[5], cond, C_VS_PYTHON), (name, v, torque[0])
            if name == "lfb.txt":
                assert close(cengine.lfb_v1(ctrl, [state], ref)[0], v[8], cond, C_VS_PYTHON)
                assert cengine.lfb_in_region(ctrl, [state], ref)[0] == bool(v[9])
            checked += 1
    assert checked == RECORDS["lfb.txt"] + RECORDS["lqr.txt"]
    assert unbounded == INFINITE_CONDITION_CASES


def test_c_plant_matches_the_dynamics_vectors():
    checked = 0
    for robot, _, v in _setups("dynamics.txt"):
        state, torque, dt, cond = v[:4], v[4], v[5], v[-1]
        d = cengine.dynamics(robot, [state], torque)[0]
        x1 = cengine.rk4_step(robot, [state], torque, dt)[0]
        assert all(close(a, b, cond, C_VS_PYTHON) for a, b in zip(d, v[6:10], strict=True))
        assert all(close(a, b, cond, C_VS_PYTHON) for a, b in zip(x1, v[10:14], strict=True))
        checked += 1
    assert checked == RECORDS["dynamics.txt"]


def test_python_reference_reproduces_the_lfb_vectors_exactly():
    """The committed numbers are the reference's own: evaluating it again gives them."""
    gen = GEN
    checked = 0
    for robot, setup, v in _setups("lfb.txt"):
        outs = gen.lfb_outputs(_controller(robot, setup), v[:4], v[4])
        assert outs[1] == int(v[6]) and outs[4] == bool(v[9])
        if math.isfinite(v[-1]):
            assert close(outs[0], v[5], v[-1], SAME_FORMULA)
        else:
            assert outs[0] == v[5]
        checked += 1
    assert checked == RECORDS["lfb.txt"]


def test_precision_of_the_built_extension_is_double():
    assert cengine.precision_bits() == 64


def test_vectors_cover_the_edge_cases():
    lfb = [(s, v) for _, s, v in _setups("lfb.txt")]
    statuses = {int(v[6]) for _, v in lfb}
    assert statuses == {0, 1, 2}, "OK, SINGULAR and NONFINITE cases"
    k1s = {s[1][0] for s, _ in lfb}
    assert min(k1s) - 1.0 < 1e-5, "a law with k1 near 1"
    assert max(abs(v[2]) for _, v in lfb if np.isfinite(v[2])) > math.pi, "large angles"
    rollout = [v for *_, v in _setups("rollout.txt")]
    assert {int(v[4]) for v in rollout} >= {0, 1, 3}
    configs = [v for k, v in parse((VECTORS / "rollout.txt").read_text()) if k == "config"]
    assert any(c[3] > 0 for c in configs) and any(c[4] > 0 for c in configs)
