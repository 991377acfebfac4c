"""The certified set lies where the law acts: no state that Omega_1 certifies is one the guarded
law refuses (SINGULAR, no torque), for both laws, in Python and in C, over many designs down to
the smallest theta_tilde each law accepts. Before the certified tilt took the guard into
account, 30 % of the certified rest starts of the reaction law designed for 3 degrees were
refused (issue 21)."""

import math

import numpy as np
import pytest

from twr import preset
from twr.controllers import lfb_reaction as lr
from twr.controllers.base import ControlStatus
from twr.controllers.lfb import LFBController, certified_tilt
from twr.controllers.lfb_reaction import (
    LFBReactionController,
    design_lfb_reaction,
    kinetic_coefficient,
    tilt_range,
)
from twr.design import design_lfb
from twr.plants.model import THETA, THETADOT, XDOT
from twr.sim.c import binding as cengine
from twr.sim.c import reaction as creaction

PAPER, HOBBY = preset("paper"), preset("hobby")
#: Paper's law: its accepted theta_tilde start at 1.81 degrees (k1 > 1 + guard).
PAPER_TILTS_DEG = (1.85, 2.2, 3.0, 10.0, 45.0, 85.0, 89.9)
#: Reaction law: from just above the low end of tilt_range (2.13 degrees on the paper robot)
#: to singularities past the floor.
REACTION_TILTS_DEG = (2.2, 3.0, 10.0, 45.0, 85.0, 89.0, 120.0)


def _controllers():
    out = []
    for params in (PAPER, HOBBY):
        for deg in PAPER_TILTS_DEG:
            g = design_lfb(params, math.radians(deg))
            out.append(pytest.param(LFBController(params, g), id=f"paper-law-{deg}"))
        low = math.degrees(tilt_range(params)[0])
        for deg in (low * 1.02, *REACTION_TILTS_DEG):
            if deg <= low:
                continue
            g = design_lfb_reaction(params, math.radians(deg))
            ctrl = LFBReactionController(params, g)
            out.append(pytest.param(ctrl, id=f"reaction-law-{deg:.4g}"))
    return out


def _certified_samples(ctrl, rng, n=4000):
    """Rest starts spread up to the certified tilt (densest at its edge) and random states of
    (theta, theta', speed error) kept where in_region is True."""
    tilt = ctrl.certified_tilt
    edge = tilt * (1.0 - np.logspace(-9, 0, 200, endpoint=False))
    rest = np.zeros((2 * edge.size, 4))
    rest[:, THETA] = np.concatenate([edge, -edge])
    p, g = ctrl.params, ctrl.gains
    # scales of Omega_1: |theta'| below sqrt(2 level0 / P(0)), |W| below sqrt(2 K / kw)
    reaction = isinstance(ctrl, LFBReactionController)
    p0 = kinetic_coefficient(0.0, g.k1, p) if reaction else g.k1 - 1.0
    rate = math.sqrt(2.0 * ctrl.omega0_level() / p0)
    w_max = math.sqrt(2.0 * ctrl.omega1_level() / g.kw)
    theta = rng.uniform(-tilt, tilt, n)
    thetap = rng.uniform(-rate, rate, n)
    w = rng.uniform(-w_max, w_max, n)
    mu = lr.mu(theta, g.k1, p) if reaction else g.k1 * np.cos(theta)
    rand = np.zeros((n, 4))
    rand[:, THETA] = theta
    rand[:, THETADOT] = thetap / p.time_scale
    rand[:, XDOT] = (1.0 + p.a) * (w - mu * thetap) * p.speed_scale
    states = np.concatenate([rest, rand])
    return states[ctrl.in_region(states)]


@pytest.mark.parametrize("ctrl", _controllers())
def test_the_law_acts_on_every_certified_state(ctrl):
    states = _certified_samples(ctrl, np.random.default_rng(21))
    # the rest starts at the edge are all certified, so the sample reaches the boundary
    assert len(states) > 800
    assert np.max(np.abs(states[:, THETA])) > ctrl.certified_tilt * (1 - 1e-8)
    out = ctrl(states)
    refused = out.status != ControlStatus.OK
    assert not refused.any(), states[refused][:3]
    assert np.all(np.isfinite(out.torque))


@pytest.mark.parametrize("ctrl", _controllers())
def test_the_c_law_acts_on_every_state_its_monitor_certifies(ctrl):
    states = _certified_samples(ctrl, np.random.default_rng(5), n=800)
    if isinstance(ctrl, LFBReactionController):
        certified = creaction.reaction_lfb_in_region(ctrl, states)
        _, status = creaction.reaction_control(ctrl, states)
    else:
        certified = cengine.lfb_in_region(ctrl, states)
        _, status = cengine.control(ctrl, states)
    assert certified.all()
    assert np.all(status[certified] == ControlStatus.OK)


@pytest.mark.parametrize("ctrl", _controllers())
def test_past_the_certified_tilt_the_guard_refuses_at_rest(ctrl):
    """The band between the certified tilt and the singularity is refused and not certified:
    the bound is where the guard starts, not merely inside it."""
    tilt = ctrl.certified_tilt
    assert tilt <= ctrl.theta_tilde
    if tilt >= math.pi / 2:  # capped at the floor, the guard lies past it
        return
    band = np.zeros((3, 4))
    band[:, THETA] = tilt + np.array([1e-6, 0.5, 1.0]) * (ctrl.theta_tilde - tilt)
    assert not ctrl.in_region(band).any()
    assert np.all(ctrl(band).status == ControlStatus.SINGULAR)


def test_the_issue_start_is_no_longer_certified():
    """Paper robot, reaction law designed for 85 degrees, from rest at 84.9827 degrees: refused
    by the guard, and so not certified (it was)."""
    ctrl = LFBReactionController(PAPER, design_lfb_reaction(PAPER, math.radians(85.0)))
    state = [0.0, 0.0, math.radians(84.9827), 0.0]
    assert ctrl(state).status == ControlStatus.SINGULAR
    assert not ctrl.in_region(state)


def test_the_paper_certified_tilt_is_where_the_guard_starts():
    """|1 - k1 cos^2| equals the guard at the certified tilt, to rounding."""
    for k1 in (1.0015, 1.1, 3.0, 131.0):
        for guard in (1e-3, 1e-6):
            c = math.cos(certified_tilt(k1, guard))
            assert abs(abs(1.0 - k1 * c * c) - guard) < 1e-12 * k1
