"""twr animate, twr region --plot, twr compare and twr experiment --robot/--scenario: files
written, numbers that match the library, and one-line errors."""

import json
import math

import numpy as np
import pytest
from matplotlib import animation as mpl_animation
from PIL import Image

import twr
from tools import run_cli
from twr.analysis.metrics import summary
from twr.cli import main
from twr.figures.animation import frame_times, load_run
from twr.figures.compare import compare
from twr.figures.drawing import RobotArtist, render_rgb


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("run")
    code = main(
        ["simulate", "--controller", "lqr", "--pitch0", "20", "--t-final", "2", "--dt", "0.01",
         "--out", str(out), "--json"]
    )  # fmt: skip
    assert code == 0
    return out


def test_animate_writes_a_gif_whose_frames_follow_the_run(capsys, run_dir, tmp_path):
    gif = tmp_path / "run.gif"
    code, out, _ = run_cli(capsys, "animate", str(run_dir), "--out", str(gif), "--fps", "10")
    assert code == 0 and "wrote" in out
    traj, params = load_run(run_dir)
    with Image.open(gif) as image:
        # 2 s at 10 frames/s of video and 1 s of simulation per second: 21 frames
        assert image.n_frames == len(frame_times(traj, 10.0, 1.0, 300)) == 21
        first = np.asarray(image.convert("RGB"))
        image.seek(image.n_frames - 1)
        last = np.asarray(image.convert("RGB"))
    assert np.any(first != last)  # the robot moved (20 deg to upright)


def test_animate_mp4_needs_ffmpeg_or_writes_one(capsys, run_dir, tmp_path):
    mp4 = tmp_path / "run.mp4"
    code, _, err = run_cli(capsys, "animate", str(run_dir), "--out", str(mp4), "--max-frames", "5")
    if mpl_animation.writers.is_available("ffmpeg"):
        assert code == 0 and mp4.stat().st_size > 0
    else:
        assert code == 2 and "needs ffmpeg" in err and len(err.strip().splitlines()) == 1


@pytest.mark.parametrize(
    "args, needle",
    [(["--out", "x.avi"], "must end in one of"), (["--out", "x.gif", "--fps", "0"], "--fps")],
)
def test_animate_bad_input_is_one_line(capsys, run_dir, args, needle):
    code, _, err = run_cli(capsys, "animate", str(run_dir), *args)
    assert code == 2 and needle in err and len(err.strip().splitlines()) == 1


def test_animate_of_a_directory_without_a_run(capsys, tmp_path):
    code, _, err = run_cli(capsys, "animate", str(tmp_path), "--out", str(tmp_path / "a.gif"))
    assert code == 2 and "no trajectory.npz" in err


def test_robot_artist_draws_the_body_at_its_pitch():
    from matplotlib.figure import Figure

    p = twr.preset("paper")
    ax = Figure().add_subplot()
    robot = RobotArtist(ax, p)
    robot.update([1.0, 0.0, math.radians(30.0), 0.0], 12.0)
    x, y = robot.body.get_data()
    assert math.degrees(math.atan2(x[1] - x[0], y[1] - y[0])) == pytest.approx(30.0)
    assert math.hypot(x[1] - x[0], y[1] - y[0]) == pytest.approx(2 * p.l)
    assert robot.wheel.center == (1.0, p.r)
    assert render_rgb(p, [0, 0, 0.2, 0]).shape == (300, 400, 3)


def test_region_plot_with_the_empirical_roa(capsys, tmp_path):
    png = tmp_path / "region.png"
    code, out, _ = run_cli(
        capsys, "region", "--gains", "designed", "--theta-tilde", "60", "--plot", str(png),
        "--roa", "2", "--json",
    )  # fmt: skip
    assert code == 0 and json.loads(out)["plot"] == str(png)
    with Image.open(png) as image:
        assert image.size[0] > 300


def test_region_roa_without_plot_is_one_line(capsys):
    code, _, err = run_cli(capsys, "region", "--roa", "2")
    assert code == 2 and "--roa draws on the plot" in err


def test_compare_table_and_files_match_the_library(capsys, tmp_path):
    code, out, _ = run_cli(
        capsys, "compare", "--pitch0", "15", "--t-final", "3", "--dt", "0.002",
        "--gains", "designed", "--theta-tilde", "60", "--out", str(tmp_path), "--json",
    )  # fmt: skip
    assert code == 0
    data = json.loads(out)["controllers"]
    assert set(data) == {"LFB", "LQR"}
    p = twr.preset("paper")
    from twr.design import design_lfb, lqr_default_weights

    q, r = lqr_default_weights(p)  # the command line's default LQR
    lqr = twr.LQRController.lqr(p, q=q, r=r)
    lfb = twr.LFBController(p, design_lfb(p, math.radians(60)))
    x0 = [0.0, 0.0, math.radians(15.0), 0.0]
    results = compare(p, [lfb, lqr], x0, t_final=3.0, dt=0.002)
    for r in results:
        assert data[r.name]["ise_pitch_rad2s"] == pytest.approx(r.metrics["ise_pitch_rad2s"])
        assert r.metrics == summary(r.trajectory)
    assert (tmp_path / "figure.png").is_file() and (tmp_path / "metrics.json").is_file()
    code, out, _ = run_cli(capsys, "compare", "--pitch0", "15", "--t-final", "1")
    assert code == 0 and "ISE of pitch" in out and "LQR" in out.splitlines()[0]


def test_experiment_on_a_users_robot_and_scenario(capsys, tmp_path):
    robot = tmp_path / "robot.toml"
    robot.write_text('[robot]\nbase = "paper"\nM = 60.0\nl = 0.3\n')
    scenario = tmp_path / "scenario.toml"
    scenario.write_text("[run]\npitch0_deg = 40.0\nt_final_s = 2.0\n")
    args = ["experiment", "E1", "--quick", "--robot", str(robot), "--scenario", str(scenario)]
    code, out, _ = run_cli(capsys, *args, "--show-scenario")
    shown = json.loads(out)
    assert code == 0 and shown["robot"]["M"] == 60.0 and shown["robot"]["l"] == 0.3
    assert shown["run"]["pitch0_deg"] == 40.0 and shown["lfb"]["theta_tilde_deg"] == 86.0
    assert shown["run"]["t_final_s"] == 2.0  # the user's entry wins over the packaged [quick]
    code, out, _ = run_cli(capsys, *args)
    metrics = json.loads(out)["metrics"]
    assert code == 0 and metrics["pitch0_deg"] == 40.0
    # the designed run is the library's simulation of that robot from 40 degrees
    p = twr.preset("paper").replace(M=60.0, l=0.3)
    from twr.experiments.common import lfb_controller

    ctrl = lfb_controller(p, 86.0, "designed")
    traj = twr.simulate(
        params=p, controller=ctrl, initial_state=[0, 0, math.radians(40.0), 0], t_final=2.0,
        dt=0.004, speed_ref=0.5, record_every=10,
    )  # fmt: skip
    assert metrics["designed"]["peak_torque_Nm"] == pytest.approx(summary(traj)["peak_torque_Nm"])


def test_experiment_bad_scenario_is_one_line(capsys, tmp_path):
    scenario = tmp_path / "s.toml"
    scenario.write_text("[nonsense]\nx = 1\n")
    code, _, err = run_cli(capsys, "experiment", "E1", "--scenario", str(scenario))
    assert code == 2 and "unknown tables ['nonsense']" in err
