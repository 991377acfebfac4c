"""The page's generated files (web/tools/gen_web_vectors.py): the vectors web.json, the page's
defaults and the wasm argument layout (generated.js, twr_web_io.h) equal a fresh regeneration
from the library, so the page, its C glue and its tests cannot drift from Python or each other."""

from __future__ import annotations

import importlib.util
import json
import re
from pathlib import Path

import numpy as np
import pytest

from twr.design import (
    DEFAULT_REACTION_THETA_TILDE_DEG,
    DEFAULT_THETA_TILDE_DEG,
    lqr_default_weights,
)
from twr.params import RobotParams

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def gen():
    path = ROOT / "web" / "tools" / "gen_web_vectors.py"
    spec = importlib.util.spec_from_file_location("gen_web_vectors", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def fresh(gen):
    return gen.outputs()


def test_committed_files_equal_a_fresh_regeneration(gen, fresh):
    assert len(fresh) == 3
    assert gen.stale_files(fresh) == []


def test_a_drifted_lapack_entry_is_reported(gen, fresh, tmp_path):
    """A Kalman gain of web.json moved by a hundred times its tolerance is drift, by a tenth
    of it not; an entry computed without LAPACK (the LFB laws) is checked bit for bit."""
    from tolerances import KALMAN_REGENERATION

    path = next(p for p in fresh if p.name == "web.json")
    copy = tmp_path / path.name

    def stale_after(change):
        data = json.loads(fresh[path])
        change(data)
        copy.write_text(json.dumps(data))
        return gen.stale_files({copy: fresh[path]}) == [copy]

    def kalman(factor):
        def change(data):
            gain = data["feedback"]["kalman"][0]["K"]
            scale = max(abs(v) for row in gain for v in row)
            gain[0][0] += factor * KALMAN_REGENERATION * scale

        return change

    assert stale_after(kalman(100.0)) and not stale_after(kalman(0.1))

    def one_ulp(data):  # the first LFB torque of the laws
        torques = data["laws"]["paper"]["lfb"][0]["torque"]
        torques[0] = float(np.nextafter(torques[0], np.inf))

    assert stale_after(one_ulp)


def test_a_drifted_file_is_reported(gen, fresh, tmp_path):
    path = next(p for p in fresh if p.name == "generated.js")
    copy = tmp_path / path.name
    copy.write_text(fresh[path].replace('"theta_tilde_deg": ', '"theta_tilde_deg": 1'))
    assert gen.stale_files({copy: fresh[path]}) == [copy]


def test_page_defaults_are_the_library_s(fresh):
    text = next(t for p, t in fresh.items() if p.name == "generated.js")
    defaults = json.loads(re.search(r"DEFAULTS = Object.freeze\((.*?)\);", text).group(1))
    assert defaults["theta_tilde_deg"] == DEFAULT_THETA_TILDE_DEG
    # each plant's LFB design has its own default tilt; the page starts on the paper plant
    assert defaults["reaction_theta_tilde_deg"] == DEFAULT_REACTION_THETA_TILDE_DEG
    assert defaults["plant"] == "paper"
    # the page's default LQR weights follow the robot by the rule of the library (the vectors
    # hold it for each robot; lqr.test.js checks the page's defaultLqrWeights against them)
    assert "lqr_q" not in defaults and "lqr_r" not in defaults
    vectors = json.loads(next(t for p, t in fresh.items() if p.name == "web.json"))
    for entry in vectors["robots"]:
        q, r = lqr_default_weights(RobotParams(**entry["params"]))
        assert entry["lqr_default"] == {"q": list(q), "r": r}


def test_c_and_js_layouts_are_the_same_table(fresh):
    header = next(t for p, t in fresh.items() if p.name == "twr_web_io.h")
    js = next(t for p, t in fresh.items() if p.name == "generated.js")
    c = {k: int(v) for k, v in re.findall(r"#define WEB_IO_(\w+) (\d+)", header)}
    io = json.loads(re.search(r"IO = Object.freeze\((.*?)\);", js).group(1))
    assert c == io and c["SIZE"] == 32
    # the setup block does not overlap (the state and torque slots reuse index 0 on purpose)
    spans = {"K3": 3, "K4": 4}
    setup = {k: v for k, v in c.items() if k not in ("SIZE", "STATE", "TORQUE")}
    used = [i for k, v in setup.items() for i in range(v, v + spans.get(k, 1))]
    assert len(used) == len(set(used)) and max(used) < c["SIZE"]
