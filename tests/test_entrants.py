"""The arena's entrants: the registry builds every law for both robot presets on both planar
plants, each says its rule and its reference, and the new entrants bring both robots back to
the upright on both plants from a small tilt in the 200 Hz sampled loop."""

import importlib
import json
import math
import pathlib
import re
import sys

import numpy as np
import pytest

from twr.controllers.base import ControlStatus
from twr.controllers.linear_model import upright_model
from twr.controllers.sampled import DEFAULT_CONTROL_PERIOD
from twr.design.entrants import ENTRANT_NAMES, design_entrant, entrant_designs
from twr.params import preset
from twr.plants.model import THETA, THETADOT, XDOT
from twr.sim.batching import MemberwiseController, RobotBatch
from twr.sim.loop import SimStatus
from twr.sim.simulate import simulate

ROOT = pathlib.Path(__file__).resolve().parents[1]
ROBOTS = ("paper", "hobby")
PLANTS = ("paper", "reaction")
#: The entrants run here (the nonlinear MPC has its own short test: IPOPT per sample is slow).
RUN = ("pole-placement", "pid-cascade", "sliding-mode", "energy-shaping", "mpc-linear")
#: Start: 0.1 rad (5.7 degrees) of tilt at rest.
TILT0 = 0.1
#: Horizon of the runs, s: every law's linear loop is at least as fast as the cascade's speed
#: loop, -0.64 1/s on the paper's robot on the reaction plant, which a tilt barely excites.
HORIZON = 3.0
#: Integration step, s: one per control period (RK4 of the plant under a held torque; its
#: fastest open-loop mode, the unstable pole near 9 1/s, has |lambda| dt = 0.05).
DT = DEFAULT_CONTROL_PERIOD
#: Back at the upright: |theta| and the pitch rate below 1 % of the start's scale (TILT0 rad,
#: TILT0 sqrt(g/l) rad/s) and the speed below 1 cm/s.
UPRIGHT_TILT = 1e-2 * TILT0
UPRIGHT_SPEED = 1e-2


def test_every_name_is_registered_once():
    assert tuple(entrant_designs()) == ENTRANT_NAMES
    assert ENTRANT_NAMES == (
        "lfb-paper", "lfb-reaction", "lqr", "pole-placement", "pid-cascade", "sliding-mode",
        "energy-shaping", "mpc-linear", "mpc-nonlinear",
    )  # fmt: skip


@pytest.mark.parametrize("name", [n for n in ENTRANT_NAMES if not n.startswith(("lfb", "lqr"))])
def test_each_new_entrant_names_its_rule_and_reference(name):
    ctrl = design_entrant(name, preset("hobby"), "reaction")
    described = ctrl.describe()
    assert described["rule"] and described["reference"]
    json.dumps(described, allow_nan=False)  # strict JSON, for reports
    assert described["plant"] == "reaction"
    assert hasattr(ctrl, "control_period")
    if ctrl.control_period is not None:  # a law with memory can be reset
        ctrl.reset()


@pytest.mark.parametrize("name", ENTRANT_NAMES)
def test_every_entrant_flags_a_non_finite_state(name):
    law = design_entrant(name, preset("paper"), "reaction")
    assert law.control_period in (None, DEFAULT_CONTROL_PERIOD)
    out = law(np.array([[0.0, np.nan, 0.05, 0.0], [0.0, 0.0, 0.05, 0.0]]))
    assert out.status.tolist() == [ControlStatus.NONFINITE, ControlStatus.OK]
    assert out.torque[0] == 0.0 and np.isfinite(out.torque[1])


def test_bad_names_and_options_are_one_line_errors():
    with pytest.raises(ValueError, match="entrant must be one of"):
        design_entrant("pid", preset("paper"))
    with pytest.raises(ValueError, match=r"entrant 'sliding-mode'.*'gain'"):
        design_entrant("sliding-mode", preset("paper"), gain=3.0)
    with pytest.raises(ValueError, match="unexpected keyword argument 'gain'"):
        design_entrant("mpc-linear", preset("paper"), gain=3.0)
    with pytest.raises(ValueError, match="ratio must be a finite number > 0"):
        design_entrant("pole-placement", preset("paper"), ratio=-1.0)
    with pytest.raises(ValueError, match="plant must be one of"):
        design_entrant("lqr", preset("paper"), "cart")
    with pytest.raises(ValueError, match="Q must be finite, symmetric and positive semidefinite"):
        design_entrant("mpc-linear", preset("paper"), q=(1.0, -1.0, 1.0))
    with pytest.raises(ValueError, match="R must be a finite number > 0"):
        design_entrant("mpc-nonlinear", preset("paper"), r=0.0)
    with pytest.raises(ValueError, match="tilt_limit must be a finite number > 0 rad"):
        design_entrant("pid-cascade", preset("paper"), tilt_limit=float("nan"))
    with pytest.raises(ValueError, match=r"tilt_bound must be in \(0, pi/2\) rad"):
        design_entrant("sliding-mode", preset("paper"), tilt_bound=2.0)


@pytest.mark.parametrize("plant", PLANTS)
def test_new_entrants_bring_both_robots_back_to_the_upright(plant):
    # one batch per plant: member (robot, entrant), each robot's law designed for it
    members = [(robot, name) for robot in ROBOTS for name in RUN]
    laws = [design_entrant(name, preset(robot), plant) for robot, name in members]
    for law in laws:
        if law.control_period is not None:
            assert law.control_period == DEFAULT_CONTROL_PERIOD
            law.reset()
    traj = simulate(
        params=RobotBatch.of([preset(robot) for robot, _ in members]),
        controller=MemberwiseController(laws, range(len(laws))),
        plant=plant,
        initial_state=np.tile([0.0, 0.0, TILT0, 0.0], (len(members), 1)),
        t_final=HORIZON,
        dt=DT,
        control_period=DEFAULT_CONTROL_PERIOD,
        record_every=200,
        engine="numpy",
    )
    for i, (robot, name) in enumerate(members):
        who = f"{name} on the {robot} robot, {plant} plant"
        assert traj.status[i] == SimStatus.COMPLETED, f"{who}: {traj.message[i]}"
        end = traj.state[i, -1]
        rate_scale = TILT0 / preset(robot).time_scale
        assert abs(end[THETA]) < UPRIGHT_TILT, f"{who}: theta = {end[THETA]:.3g} rad"
        assert abs(end[THETADOT]) < 1e-2 * rate_scale, f"{who}: thetadot = {end[THETADOT]:.3g}"
        assert abs(end[XDOT]) < UPRIGHT_SPEED, f"{who}: xdot = {end[XDOT]:.3g} m/s"


def test_the_numbers_docs_arena_quotes_are_current():
    text = re.sub(r"\s+", " ", (ROOT / "docs" / "arena.md").read_text())
    for robot in ROBOTS:
        for plant in PLANTS:
            row = re.search(rf"\| {robot}, {plant} \| ([\d.]+) \| ([\d.]+) \| ([\d.]+) \|", text)
            assert row, f"docs/arena.md: no row for {robot}, {plant}"
            model = upright_model(preset(robot), plant)
            now = (model.unstable_pole, model.g_eff, model.speed_zero)
            for quoted, value in zip(row.groups(), now, strict=True):
                assert quoted == f"{value:.{len(quoted.split('.')[1])}f}", (robot, plant)
    region = re.search(
        r"theta_tilde = ([\d.]+) degrees for the paper's robot and ([\d.]+) for the hobby robot "
        r"on the paper's plant, ([\d.]+) and ([\d.]+) on the reaction plant; from rest the "
        r"certified set reaches ([\d.]+) and ([\d.]+) degrees \(paper's plant\), ([\d.]+) and "
        r"([\d.]+) \(reaction\)",
        text,
    )
    assert region, "docs/arena.md: the energy-shaping region sentence"
    gains = [design_entrant("energy-shaping", preset(r), p).gains for p in PLANTS for r in ROBOTS]
    now = [math.degrees(g.theta_tilde) for g in gains]
    now += [math.degrees(g.certified_rest_tilt()) for g in gains]
    assert list(region.groups()) == [f"{v:.1f}" for v in now]


def test_the_registry_needs_no_mpc_solver_until_an_mpc_is_designed(monkeypatch):
    # without the arena extra the registry loads and every other entrant is designed; an MPC
    # says what to install
    for solver in ("casadi", "osqp"):
        monkeypatch.setitem(sys.modules, solver, None)  # import fails as if not installed
    for module in ("twr.controllers.mpc_linear", "twr.controllers.mpc_nonlinear"):
        monkeypatch.delitem(sys.modules, module, raising=False)
    monkeypatch.delitem(sys.modules, "twr.design.entrants")
    registry = importlib.import_module("twr.design.entrants")
    registry.design_entrant("sliding-mode", preset("hobby"), "reaction")
    with pytest.raises(ModuleNotFoundError, match=r"needs CasADi: pip install 'twr\[arena\]'"):
        registry.design_entrant("mpc-nonlinear", preset("hobby"))
    with pytest.raises(ModuleNotFoundError, match=r"needs OSQP: .*\(osqp is not installed\)"):
        registry.design_entrant("mpc-linear", preset("hobby"))
