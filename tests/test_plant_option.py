"""Two plants everywhere: simulate(plant="reaction") on the numpy and DOP853 engines, the
--plant option of simulate / region / compare, the plant of robot files (reaction unless it
says otherwise) and of scenario files (the paper's experiments keep the paper's plant)."""

import json
import math
import re

import numpy as np
import pytest

from test_cli import run_cli
from tolerances import JSON_DIGITS, MEASURABLE_CHANGE, RK4_VS_REFERENCE
from twr import LQRController, plants, preset, simulate
from twr.analysis.metrics import summary
from twr.controllers import lfb_reaction as L
from twr.design import DEFAULT_REACTION_THETA_TILDE_DEG, lfb_gains, lqr_default_weights
from twr.firmware.config import c_literal
from twr.plants import model
from twr.sim.c import binding as cengine

PARAMS = preset("paper")
START = [0.0, 0.0, math.radians(30.0), 0.0]
REACTION_LFB = L.LFBReactionController(
    PARAMS, L.design_lfb_reaction(PARAMS, math.radians(DEFAULT_REACTION_THETA_TILDE_DEG))
)


def test_reaction_plant_is_registered():
    assert plants.get_plant("reaction").accelerations is plants.reaction.accelerations
    assert plants.PLANT_NAMES == ("paper", "reaction")


def test_numpy_and_dop853_engines_agree_on_the_reaction_plant():
    kw = dict(params=PARAMS, controller=REACTION_LFB, initial_state=START, t_final=2.0)
    rk4 = simulate(plant="reaction", engine="numpy", **kw)
    ref = simulate(plant="reaction", method="reference", **kw)
    paper = simulate(plant="paper", engine="numpy", **kw)
    assert rk4.meta["plant"] == ref.meta["plant"] == "reaction"
    assert rk4.status == ref.status == 0
    np.testing.assert_allclose(rk4.state, ref.state, rtol=0, atol=RK4_VS_REFERENCE)
    assert np.nanmax(np.abs(rk4.state - paper.state)) > MEASURABLE_CHANGE


def test_auto_engine_takes_c_for_the_reaction_plant():
    """libtwr integrates the reaction plant (twr_rollout_config.plant): auto takes it."""
    traj = simulate(
        params=PARAMS, controller=LQRController.lqr(PARAMS), initial_state=START, t_final=0.1,
        plant="reaction",
    )  # fmt: skip
    assert traj.meta["engine"] == ("c" if cengine.available() else "numpy")
    assert traj.meta["plant"] == "reaction"


def test_lqr_designed_on_the_reaction_plant_is_stable_there_and_differs():
    q, r = lqr_default_weights(PARAMS)
    ours, theirs = (
        LQRController.lqr(PARAMS, q=q, r=r, plant="reaction"),
        LQRController.lqr(PARAMS, q=q, r=r),
    )
    assert ours.plant is plants.REACTION and np.all(ours.closed_loop_eigenvalues().real < 0)
    assert np.max(np.abs(ours.K - theirs.K)) > MEASURABLE_CHANGE


def test_simulate_cli_runs_the_law_of_the_plant(capsys):
    code, out, _ = run_cli(
        capsys, "simulate", "--controller", "lfb", "--plant", "reaction", "--pitch0", "30",
        "--t-final", "2", "--json",
    )  # fmt: skip
    data = json.loads(out)
    assert code == 0 and data["plant"] == "reaction" and data["controller"] == "LFB (reaction)"
    assert data["theta_tilde_deg"] == pytest.approx(DEFAULT_REACTION_THETA_TILDE_DEG)
    lib = summary(
        simulate(params=PARAMS, controller=REACTION_LFB, initial_state=START, t_final=2.0,
                 plant="reaction")
    )  # fmt: skip
    assert data["ise_pitch_rad2s"] == pytest.approx(lib["ise_pitch_rad2s"], rel=1e-12)


def test_simulate_cli_lqr_on_the_reaction_plant(capsys):
    code, out, _ = run_cli(
        capsys, "simulate", "--controller", "lqr", "--plant", "reaction", "--pitch0", "20",
        "--t-final", "1", "--json",
    )  # fmt: skip
    data = json.loads(out)
    q, r = lqr_default_weights(PARAMS)
    K = LQRController.lqr(PARAMS, q=q, r=r, plant="reaction").K
    assert code == 0 and data["controller"] == "LQR (reaction)"
    np.testing.assert_allclose(data["K"], K, rtol=JSON_DIGITS, atol=0)  # JSON: 15 digits


def test_the_paper_scaling_is_refused_on_the_reaction_plant(capsys):
    code, _, err = run_cli(
        capsys, "simulate", "--controller", "lfb", "--plant", "reaction", "--gains", "paper",
        "--pitch0", "30",
    )  # fmt: skip
    assert code == 2 and "--gains designed only" in err and len(err.strip().splitlines()) == 1
    with pytest.raises(ValueError, match="preset of the reaction plant must be 'designed'"):
        lfb_gains(PARAMS, "paper", None, "reaction")


def test_paper_plant_tilt_stays_below_90_degrees(capsys):
    code, _, err = run_cli(capsys, "region", "--theta-tilde", "95")
    assert code == 2 and "--theta-tilde must be in (1.81, 90) degrees" in err


def test_region_cli_certifies_85_degrees_on_the_reaction_plant(capsys):
    code, out, _ = run_cli(capsys, "region", "--plant", "reaction", "--pitch0", "85", "--json")
    data = json.loads(out)
    assert code == 0 and data["plant"] == "reaction" and data["certified"] is True
    assert data["theta_tilde_deg"] == pytest.approx(DEFAULT_REACTION_THETA_TILDE_DEG)
    assert data["omega1_level"] == pytest.approx(REACTION_LFB.omega1_level())
    assert "certified_printed_constants" not in data
    code, out, _ = run_cli(capsys, "region", "--plant", "reaction", "--k1", "1.1", "--json")
    data = json.loads(out)
    # the certified tilt is where P reaches the guard, inside min(singularity, 90 deg)
    assert data["certified_tilt_deg"] == pytest.approx(math.degrees(L.certified_tilt(1.1, PARAMS)))
    assert data["theta_tilde_deg"] == pytest.approx(
        math.degrees(min(L.theta_tilde(1.1, PARAMS), L.FALL_ANGLE))
    )
    assert data["certified_tilt_deg"] < data["theta_tilde_deg"]


@pytest.mark.parametrize(
    ("text", "plant"),
    [('base = "paper"\n', "reaction"), ('base = "paper"\nplant = "paper"\n', "paper")],
)
def test_a_robot_file_is_a_reaction_plant_unless_it_says(capsys, tmp_path, text, plant):
    robot = tmp_path / "robot.toml"
    robot.write_text("[robot]\n" + text)
    assert plants.robot_file_plant(robot) == plant
    code, out, _ = run_cli(capsys, "region", "--file", str(robot), "--json")
    assert code == 0 and json.loads(out)["plant"] == plant
    assert model.holding_torque(PARAMS, 0.3, plant) != 0.0  # the plant key is not a parameter


def test_presets_keep_the_paper_plant(capsys):
    code, out, _ = run_cli(capsys, "region", "--json")
    assert code == 0 and json.loads(out)["plant"] == "paper"


def test_a_bad_plant_in_a_robot_file_is_one_line(capsys, tmp_path):
    robot = tmp_path / "robot.toml"
    robot.write_text('[robot]\nbase = "paper"\nplant = "moon"\n')
    code, _, err = run_cli(capsys, "region", "--file", str(robot))
    assert code == 2 and "plant must be one of ['paper', 'reaction']; got 'moon'" in err
    assert len(err.strip().splitlines()) == 1


def test_compare_cli_on_the_reaction_plant(capsys):
    code, out, _ = run_cli(
        capsys, "compare", "--plant", "reaction", "--pitch0", "15", "--t-final", "1", "--json"
    )
    data = json.loads(out)["controllers"]
    assert code == 0 and set(data) == {"LFB (reaction)", "LQR (reaction)"}


def test_paper_scenarios_name_the_paper_plant_and_refuse_another(capsys, tmp_path):
    from twr.experiments import ORDER, load_scenario

    for name in ORDER:
        if name in ("E1", "C1", "C2", "C3", "R", "T", "S", "N"):
            assert load_scenario(name)["robot"]["plant"] == "paper"
    assert load_scenario("H")["robot"] == {"preset": "hobby", "plant": "reaction"}  # as built
    scenario = tmp_path / "scenario.toml"
    scenario.write_text('[robot]\nplant = "reaction"\n')
    code, _, err = run_cli(capsys, "experiment", "E1", "--quick", "--scenario", str(scenario))
    assert code == 2 and "a reproduction of the paper runs on its plant" in err


def test_export_c_designs_each_law_for_the_plant(capsys, tmp_path):
    out = tmp_path / "export"
    code, _, _ = run_cli(capsys, "export-c", "--controller", "lqr", "--plant", "reaction",
                         "--out", str(out))  # fmt: skip
    header = (out / "twr_config.h").read_text()
    assert code == 0 and "--plant reaction" in header
    q, r = lqr_default_weights(PARAMS)
    K = LQRController.lqr(PARAMS, q=q, r=r, plant="reaction").K
    written = [float(x) for x in re.findall(r"#define TWR_CFG_K\d \(\(twr_real\)(\S+)\)", header)]
    assert written[:3] == list(K)  # %.17g round-trips exactly
    assert "#define TWR_CFG_PLANT 1" in header
    out = tmp_path / "lfb"
    code, _, err = run_cli(capsys, "export-c", "--controller", "lfb", "--plant", "reaction",
                           "--out", str(out))  # fmt: skip
    header = (out / "twr_config.h").read_text()
    assert code == 0 and "TWR_CFG_CONTROLLER_LFB_REACTION 1" in header, err
    design = L.design_lfb_reaction(PARAMS, math.radians(DEFAULT_REACTION_THETA_TILDE_DEG))
    assert f"#define TWR_CFG_K1 ((twr_real){c_literal(design.k1)})" in header
