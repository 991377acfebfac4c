"""MuJoCo as the independent physics: the generated model, agreement with twr's no-slip
equations for both plants, open and closed loop, while the wheels stick, and divergence once
the friction is below the bound of twr.hardware.contact."""

import json
import math

import numpy as np
import pytest

from tolerances import (
    MUJOCO_FRICTION_DEMAND,
    MUJOCO_PITCH,
    MUJOCO_STICK_SLIP_M,
    SAME_FORMULA,
)
from tools import dop853_samples, in_ci
from twr import LFBController, LQRController, preset
from twr.controllers import lfb_reaction as L
from twr.design import design_lfb
from twr.hardware import contact as C
from twr.plants import model

try:
    import mujoco
except ImportError:  # pragma: no cover - depends on the machine
    mujoco = None
    if in_ci():
        pytest.fail("mujoco not installed (install: pip install mujoco); CI=true requires it")
    pytest.skip("mujoco not installed (install: pip install mujoco)", allow_module_level=True)

from twr.sim import mujoco as S  # noqa: E402

PARAMS = preset("paper")


def _no_slip(plant, state0, t_eval, torque_of):
    return dop853_samples(
        lambda t, x: model.dynamics(PARAMS, x, torque_of(t, x), plant), state0, t_eval
    )


def test_generated_model_has_the_robot_s_masses_and_inertias():
    robot = S.MujocoRobot(PARAMS, "reaction", 1.0)
    mass = robot.model.body_mass
    chassis, left, right = (
        robot.model.body(n).id for n in ("chassis", "wheel_left", "wheel_right")
    )
    assert mass[chassis] == pytest.approx(PARAMS.M, rel=SAME_FORMULA)
    assert mass[left] + mass[right] == pytest.approx(PARAMS.m, rel=SAME_FORMULA)
    iy = robot.model.body_inertia[[left, right], 1].sum()
    assert iy == pytest.approx(PARAMS.I, rel=SAME_FORMULA)
    assert robot.model.body_ipos[chassis][2] == pytest.approx(PARAMS.l, rel=SAME_FORMULA)
    with pytest.raises(ValueError, match=r"mu .* must be a finite number in \(0, 100\]"):
        S.mjcf(PARAMS, 0.0)


@pytest.mark.parametrize("plant", ["paper", "reaction"])
def test_open_loop_agrees_with_the_no_slip_equations(plant):
    def torque(t):
        return 5.0 * math.sin(3.0 * t)

    run = S.run(
        PARAMS, plant=plant, mu=1.0, initial_state=[0, 0, 0.1, 0], t_final=0.5, torque_fn=torque
    )
    ref = _no_slip(plant, [0, 0, 0.1, 0], run.t, lambda t, x: torque(t))
    assert run.status == "completed"
    assert np.max(np.abs(run.state[:, model.THETA] - ref[:, model.THETA])) < MUJOCO_PITCH
    assert run.summary["max_slip_m"] < MUJOCO_STICK_SLIP_M


CLOSED_LOOPS = {
    "reaction-lfb": (
        "reaction",
        lambda: L.LFBReactionController(PARAMS, L.design_lfb_reaction(PARAMS, math.radians(89.0))),
        60.0,
    ),
    "reaction-lqr": ("reaction", lambda: LQRController.lqr(PARAMS, plant="reaction"), 20.0),
    "paper-lfb": (
        "paper",
        lambda: LFBController(PARAMS, design_lfb(PARAMS, math.radians(86))),
        20.0,
    ),
    "paper-lqr": ("paper", lambda: LQRController.lqr(PARAMS), 20.0),
}


@pytest.mark.parametrize("case", sorted(CLOSED_LOOPS))
def test_closed_loop_agrees_while_the_wheels_stick(case):
    plant, make, deg = CLOSED_LOOPS[case]
    ctrl = make()
    state0 = [0.0, 0.0, math.radians(deg), 0.0]
    run = S.run(PARAMS, plant=plant, mu=1.0, initial_state=state0, t_final=1.5, controller=ctrl)
    ref = _no_slip(plant, state0, run.t, lambda t, x: float(ctrl(x).torque))
    demand = C.peak_friction_demand(PARAMS, ref, ctrl(ref).torque, plant)
    assert demand < 1.0  # the no-slip run stays inside the friction cone of mu = 1
    assert run.status == "completed"
    assert np.max(np.abs(run.state[:, model.THETA] - ref[:, model.THETA])) < MUJOCO_PITCH
    assert run.summary["max_slip_m"] < MUJOCO_STICK_SLIP_M
    assert run.summary["peak_friction_demand"] == pytest.approx(demand, rel=MUJOCO_FRICTION_DEMAND)


def test_below_the_friction_bound_mujoco_slips_and_leaves_the_no_slip_model():
    """From 60 deg the reaction plant needs mu >= 0.517 whatever the controller; at mu = 0.3
    the wheels slip and MuJoCo's pitch leaves the no-slip prediction."""
    theta0 = math.radians(60.0)
    assert C.mu_lower_bound(PARAMS, theta0, "reaction") > 0.3
    ctrl = L.LFBReactionController(PARAMS, L.design_lfb_reaction(PARAMS, math.radians(89.0)))
    state0 = [0.0, 0.0, theta0, 0.0]
    run = S.run(
        PARAMS, plant="reaction", mu=0.3, initial_state=state0, t_final=1.0, controller=ctrl
    )
    ref = _no_slip("reaction", state0, run.t, lambda t, x: float(ctrl(x).torque))
    assert run.summary["max_slip_m"] > 100 * MUJOCO_STICK_SLIP_M
    assert np.max(np.abs(run.state[:, model.THETA] - ref[:, model.THETA])) > 10 * MUJOCO_PITCH
    assert not run.summary["recovered"]


def test_mujoco_command_json(capsys):
    from twr.cli import main

    args = ["mujoco", "--plant", "reaction", "--controller", "lfb", "--mu", "1.0"]
    assert main([*args, "--pitch0", "20", "--t-final", "3", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert {"status", "recovered", "max_slip_m", "peak_friction_demand"} <= set(out)
    assert out["status"] == "completed" and out["recovered"] is True
    with pytest.raises(SystemExit) as exc:
        main([*args[:-1], "-1", "--pitch0", "20"])
    assert exc.value.code == 2 and "--mu" in capsys.readouterr().err


@pytest.mark.parametrize("mu", [0.3, 0.2])
def test_twr_slip_model_agrees_with_mujoco_past_the_bound(mu):
    """Reaction plant, LQR, 20 deg: the no-slip traction exceeds mu = 0.3 and 0.2, the wheels
    slip for a while in both simulators, by the same distance and with the same pitch."""
    from tolerances import SLIP_VS_MUJOCO
    from twr.sim.slip import run_slip

    ctrl = LQRController.lqr(PARAMS, plant="reaction")
    state0 = [0.0, 0.0, math.radians(20.0), 0.0]
    ours = run_slip(PARAMS, ctrl, plant="reaction", mu=mu, initial_state=state0, t_final=1.5)
    theirs = S.run(
        PARAMS, plant="reaction", mu=mu, initial_state=state0, t_final=1.5, controller=ctrl
    )
    assert ours.summary["slip_time_s"] > 0.05
    assert ours.summary["max_slip_m"] == pytest.approx(
        theirs.summary["max_slip_m"], rel=SLIP_VS_MUJOCO
    )
    pitch = np.interp(theirs.t, ours.t, ours.state[:, model.THETA])
    assert np.max(np.abs(pitch - theirs.state[:, model.THETA])) < MUJOCO_PITCH


def test_the_command_starts_from_speed0(monkeypatch, capsys):
    """--speed0 was ignored: the run must start at that axle speed (and the model at it)."""
    from twr.cli import main

    seen = {}
    real = S.run

    def spy(params, **kwargs):
        seen.update(kwargs)
        return real(params, **kwargs)

    monkeypatch.setattr(S, "run", spy)
    args = [
        "mujoco",
        "--controller",
        "lfb",
        "--mu",
        "1.0",
        "--pitch0",
        "0",
        "--speed0",
        "0.5",
        "--t-final",
        "0.01",
    ]
    assert main([*args, "--json"]) == 0
    assert seen["initial_state"][1] == 0.5
    robot = S.MujocoRobot(PARAMS, "reaction", 1.0)
    robot.reset(seen["initial_state"])
    assert robot.state()[model.XDOT] == 0.5 and robot.wheel_speed() == pytest.approx(0.5)


def test_a_diverged_run_is_reported_as_such_not_recovered(tmp_path, monkeypatch):
    """MuJoCo resets its data when the simulation blows up and goes on from rest: the run
    ends there as "diverged", with MuJoCo's message, and nothing is written to the cwd."""
    monkeypatch.chdir(tmp_path)
    result = S.run(PARAMS, plant="reaction", mu=1.0, initial_state=[0, 0, 0.1, 0],
                   t_final=1.0, torque_fn=lambda t: 1e12)  # fmt: skip
    assert result.status == result.summary["status"] == "diverged"
    assert result.summary["recovered"] is False
    assert "unstable" in result.summary["message"]
    assert len(result.t) == 1  # the samples end before the reset
    assert list(tmp_path.iterdir()) == []  # no MUJOCO_LOG.TXT
    healthy = S.run(PARAMS, plant="reaction", mu=1.0, initial_state=[0, 0, 0.1, 0],
                    t_final=0.2, torque_fn=lambda t: 0.0)  # fmt: skip
    assert healthy.status != "diverged" and "message" not in healthy.summary


@pytest.mark.parametrize("json_out", [False, True])
def test_twr_mujoco_exits_1_with_one_line_when_the_integration_diverged(
    tmp_path, monkeypatch, capsys, json_out
):
    """A diverged MuJoCo run is not a result: the command prints what it has, says so in one
    line on stderr and exits 1 (a fall or a recovery exits 0)."""
    from twr.cli import main

    monkeypatch.chdir(tmp_path)
    real = S.run

    def blowing_up(params, **kw):  # the law replaced by a torque MuJoCo cannot integrate
        kw.pop("controller")
        return real(params, **kw, torque_fn=lambda t: 1e12)

    monkeypatch.setattr(S, "run", blowing_up)
    args = ["mujoco", "--plant", "reaction", "--controller", "lfb", "--mu", "1", "--pitch0", "5"]
    args += ["--t-final", "0.2"]
    assert main(args + (["--json"] if json_out else [])) == 1
    out, err = capsys.readouterr()
    assert len(err.strip().splitlines()) == 1
    assert err.startswith("twr mujoco: MuJoCo's integration diverged") and "unstable" in err
    assert ("diverged" in json.loads(out)["status"]) if json_out else "diverged" in out
    monkeypatch.setattr(S, "run", real)
    assert main([*args, "--json"]) == 0


@pytest.mark.parametrize(
    "options",
    [["--controller", "lqr", "--theta-tilde", "60"], ["--controller", "lfb", "--q", "1,2,3"]],
)
def test_options_of_the_other_controller_are_refused(capsys, options):
    from twr.cli import main

    assert main(["mujoco", "--mu", "1", "--pitch0", "5", *options]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "is for --controller" in err
