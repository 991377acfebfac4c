"""Numbers the README and the docs quote equal what the package computes now, for the key
quantities that are cheap to compute here (issue 21: prose that drifted from the results).
Each entry finds the quoted number by the words around it and recomputes it."""

import math
import pathlib
import re

import pytest

from twr import preset
from twr.controllers.lfb import LFBController
from twr.controllers.lfb import certified_tilt as paper_certified_tilt
from twr.controllers.lfb import k1_for_theta_tilde as paper_k1
from twr.controllers.lfb_reaction import (
    LFBReactionController,
    certified_tilt,
    design_lfb_reaction,
    k1_for_theta_tilde,
)
from twr.design import design_lfb, slowest_rate_bound
from twr.design.matching import loop_settling_time
from twr.sim.simulate import simulate

ROOT = pathlib.Path(__file__).resolve().parents[1]
PAPER = preset("paper")
#: M's runs: rest at the start, 80 s, RK4 at 2 ms (scenarios/M.toml).
M_RUN = dict(t_final=80.0, dt=2e-3, record_every=25)


def _quoted(path: str, pattern: str) -> str:
    text = re.sub(r"\s+", " ", (ROOT / path).read_text())
    found = re.search(pattern, text)
    assert found, f"{path}: no match for {pattern!r}"
    return found.group(1)


def _m_run(ctrl, pitch_deg: float, plant: str):
    x0 = [0.0, 0.0, math.radians(pitch_deg), 0.0]
    return simulate(params=PAPER, controller=ctrl, initial_state=x0, plant=plant, **M_RUN)


@pytest.fixture(scope="module")
def m_laws():
    paper = LFBController(PAPER, design_lfb(PAPER, math.radians(87.0)))
    reaction = LFBReactionController(PAPER, design_lfb_reaction(PAPER, math.radians(89.0)))
    return paper, reaction


def test_the_slowest_rate_bound_the_readme_quotes():
    quoted = _quoted("README.md", r"slowest-rate bound \(([\d.]+) s⁻¹ for θ̃ = 86°\)")
    rate = slowest_rate_bound(PAPER, paper_k1(math.radians(86.0)))
    assert quoted == f"{rate:.3f}"


def test_the_certified_tilts_the_docs_quote():
    p85 = _quoted("docs/reaction-plant.md", r"\(([\d.]+)° for θ̃ = 85° on the paper robot")
    p3 = _quoted("docs/reaction-plant.md", r"on the paper robot, ([\d.]+)° for 3°\)")
    for text, deg in ((p85, 85.0), (p3, 3.0)):
        tilt = certified_tilt(k1_for_theta_tilde(math.radians(deg), PAPER), PAPER)
        assert text == f"{math.degrees(tilt):.2f}"
    e85 = _quoted("docs/errata.md", r"a little inside θ̃ \(([\d.]+)° for θ̃ = 85°")
    assert e85 == f"{math.degrees(paper_certified_tilt(paper_k1(math.radians(85.0)))):.3f}"


def test_the_reaction_plant_figures_of_the_readme(m_laws):
    paper, reaction = m_laws
    own = _m_run(reaction, 85.0, "reaction")
    loop = _quoted("README.md", r"its 2 % loop settling time is ([\d.]+) s \(pitch")
    pitch = _quoted("README.md", r"loop settling time is [\d.]+ s \(pitch ([\d.]+) s;")
    assert loop == f"{loop_settling_time(own):.2f}"
    assert pitch == f"{loop_settling_time(own, 'pitch'):.2f}"
    theirs = _quoted("README.md", r"pitch [\d.]+ s; the paper's law on its plant: ([\d.]+) s\)")
    assert theirs == f"{loop_settling_time(_m_run(paper, 85.0, 'paper')):.1f}"
    wrong = {start: _m_run(paper, start, "reaction") for start in (85.0, 28.0)}
    r85 = _quoted("README.md", r"its V1 rises to (\d+) times its start value from 85°")
    r28 = _quoted("README.md", r"start value from 85° \((\d+) times from 28°")
    assert r85 == f"{wrong[85.0].step_metrics['lyapunov_max_ratio']:.0f}"
    assert r28 == f"{wrong[28.0].step_metrics['lyapunov_max_ratio']:.0f}"
    off = _quoted("README.md", r"still ([\d.]+) m/s off at 80 s from 85°")
    assert off == f"{abs(wrong[85.0].xdot[-1]):.2f}"


def test_the_speed_band_figures_of_the_readme():
    """E1's and C1's loop settling of the designed LFB (θ̃ = 86°) from rest at 85°, with the
    relative band and with the absolute 0.02 m/s band."""
    from twr.sim.stepmetrics import SPEED_BAND_M_S

    ctrl = LFBController(PAPER, design_lfb(PAPER, math.radians(86.0)))
    x0 = [0.0, 0.0, math.radians(85.0), 0.0]
    runs = {
        ref: simulate(params=PAPER, controller=ctrl, initial_state=x0, speed_ref=ref, **M_RUN)
        for ref in (0.5, 0.0)
    }
    e1 = _quoted("README.md", r"E1's designed gains take (\d+) s \(the speed's band")
    e1_abs = _quoted("README.md", r"0.5 m/s reference; ([\d.]+) s with a 0.02 m/s band\)")
    c1_abs = _quoted("README.md", r"the designed LFB takes ([\d.]+) s\) the Bryson")
    assert e1 == f"{loop_settling_time(runs[0.5]):.0f}"
    assert e1_abs == f"{loop_settling_time(runs[0.5], speed_band_m_s=SPEED_BAND_M_S):.1f}"
    assert c1_abs == f"{loop_settling_time(runs[0.0], speed_band_m_s=SPEED_BAND_M_S):.1f}"
