"""The bad-input corpus: command lines, robot files and API calls that must each be refused
with exit code 2 (or a ValueError) and one line that names the option or field, with no
traceback and no NaN shown (docs/conventions.md, "Limits on inputs")."""

from __future__ import annotations

import math
import re
import subprocess
import sys

import numpy as np
import pytest

import twr
from twr.cli import main
from twr.controllers import LFBController, LFBGains, LQRController
from twr.design import design_lfb
from twr.hardware.sensing import SensorModel
from twr.sim.c.binding import rollout_final

SIM = ["simulate", "--controller", "lfb", "--pitch0", "5", "--t-final", "1"]
LQR = ["simulate", "--controller", "lqr", "--pitch0", "5", "--t-final", "1"]
SAMPLED = [*SIM, "--control-period", "0.01"]
SIM3D = ["simulate", "--model", "3d", "--t-final", "0.1"]

# (command line, words the one error line must contain)
CLI_CASES = [
    ([*SIM, "--k1", "1.000000000000001"], "--k1 must be greater than 1.001"),
    ([*SIM, "--k1", "1.0005"], "got 1.0005"),
    ([*LQR, "--r", "1e-300"], "--r 1e-300"),
    ([*LQR, "--r", "1e300"], "--r 1e+300"),
    ([*LQR, "--q", "1e300,1,1"], "--q"),
    ([*SAMPLED, "--noise", "1,1,1", "--seed", "-1"], "--seed"),
    ([*SAMPLED, "--noise", "1,1"], "--noise"),
    ([*SIM, "--delay", "2"], "--control-period"),
    ([*SIM, "--control-period", "0.0015"], "--control-period must be a positive multiple of --dt"),
    ([*SIM, "--control-period", "1", "--t-final", "0.5"], "--control-period must be at most"),
    ([*SIM, "--dt", "0.06"], "--t-final must be a whole multiple of --dt = 0.06 s"),
    ([*SIM, "--dt", "1e-320"], "--dt ="),
    ([*SIM[:-1], "10000", "--dt", "1e-6"], "--record-every = 1 keeps 1e+10 samples"),
    ([*SIM, "--t-final", "-1"], "--t-final"),
    ([*SIM, "--t-final", "inf"], "--t-final"),
    ([*SIM, "--dt", "true"], "--dt"),
    ([*SIM, "--torque-limit", "0"], "--torque-limit"),
    ([*SIM, "--record-every", "0"], "--record-every"),
    (["simulate", "--controller", "lfb", "--pitch0", "nan"], "--pitch0"),
    (["simulate", "--controller", "lfb", "--pitch0", "100"], "--pitch0"),
    ([*SIM, "--kd", "-1"], "--kd"),
    ([*SIM, "--theta-tilde", "95"], "--theta-tilde"),
    ([*SIM, "--theta-tilde", "1e-320"], "--theta-tilde must be in (1.81, 90) degrees"),
    ([*SIM, "--out", ""], "--out"),
    (["compare", "--pitch0", "5", "--t-final", "1", "--dt", "0.06"], "--t-final"),
    (["export-c", "--controller", "lfb", "--out", ""], "--out"),
    (["region", "--plot", "region.xyz"], "--plot"),
    (["reproduce", "--only", "Z9"], "--only"),
    (["experiment", "Z9"], "NAME"),
    (["animate", "no-such-run", "--out", "run.gif"], "RUN_DIR"),
    (["animate", "no-such-run", "--out", "run.avi"], "--out"),
    (["experiment", "E1", "--scenario", "no-such.toml"], "scenario file no-such.toml"),
    ([*SIM, "--method", "reference", "--engine", "c"], "--engine c picks the fixed-step RK4"),
    ([*SIM, "--method", "reference", "--engine", "numpy"], "--method reference is scipy's"),
    (["experiment", "E1", "--scenario", "."], "scenario file . is a folder"),
    (["experiment", "E1", "--scenario", "/dev/zero"], "scenario file /dev/zero does not exist or"),
    (["simulate", "--model", "2.5d"], "argument --model: invalid choice: '2.5d'"),
    (
        [*SIM3D, "--speed-ref", "1", "--yaw-rate-ref", "7"],
        "--yaw-rate-ref must be in (-6.31746, 6.31746)",
    ),
    ([*SIM3D, "--yaw-rate-ref", "nan"], "--yaw-rate-ref"),
    ([*SIM, "--yaw-rate-ref", "1"], "--yaw-rate-ref is for --model 3d"),
    (["simulate", "--controller", "lfb"], "--pitch0 is required with --model planar"),
    (["simulate", "--pitch0", "5"], "--controller is required with --model planar"),
    ([*SIM3D, "--engine", "c"], "--engine c runs the planar model"),
    ([*SIM3D, "--plant", "paper"], "--plant paper has no 3-D model"),
    ([*SIM3D, "--control-period", "0.01"], "--control-period is for --model planar"),
    ([*SIM3D, "--motor"], "--motor is for --model planar"),
    ([*SIM3D, "--ref-file", "no-such.csv"], "reference file no-such.csv does not exist"),
    ([*SIM3D, "--ref-file", "p.csv", "--speed-ref", "1"], "--ref-file gives both references"),
    ([*SIM3D, "--ref-file", "p.txt"], "reference file p.txt must end in .csv or .toml"),
    (["drive", "circle"], "PATH must be one of ['figure-eight', 'lane-change'] or a .csv"),
    (["drive", "no-such.csv"], "path file no-such.csv does not exist"),
    (["drive", "lane-change", "--speed", "0"], "--speed"),
    (["drive", "lane-change", "--speed", "9"], "--speed"),
    (["drive", "lane-change", "--lookahead", "inf"], "--lookahead"),
    (["drive", "lane-change", "--dt", "0.5"], "--dt: must be in (0, 0.1] s"),
    (["drive", "lane-change", "--t-final", "0.031"], "--t-final must be a whole multiple of --dt"),
]

# (path file name, text, words): each through `twr drive`
PATH_FILES = [
    ("one.csv", "x_m,y_m\n1,2\n", "must have at least 2 waypoints; got 1"),
    ("nan.csv", "x_m,y_m\n0,0\nnan,1\n", "row 3: x_m must be a finite number; got 'nan'"),
    (
        "inf.toml",
        "[path]\nx_m = [0.0, inf]\ny_m = [0.0, 1.0]\n",
        "path.x_m[1] must be a finite number",
    ),
    ("same.csv", "x_m,y_m\n1,1\n1,1\n1,1\n", "all 3 waypoints are the same point"),
    ("twice.csv", "x_m,y_m\n0,0\n1,0\n1,0\n2,0\n", "waypoints 2 and 3 are the same point"),
    ("far.csv", "x_m,y_m\n0,0\n1e5,0\n", "waypoint 2 must be finite numbers in [-10000, 10000] m"),
    ("header.csv", "x,y\n0,0\n1,0\n", "the first row must be the header x_m,y_m"),
    ("short.csv", "x_m,y_m\n0,0\n1\n", "row 3: needs 2 values; got 1"),
    ("empty.csv", "x_m,y_m\n", "has no rows of x_m, y_m"),
    ("keys.toml", "[path]\nx_m = [0, 1]\n", "missing ['y_m']"),
    ("lengths.toml", "[path]\nx_m = [0, 1]\ny_m = [0]\n", "must have one length; got x_m 2, y_m 1"),
    ("table.toml", "x_m = [0, 1]\ny_m = [0, 1]\n", "must hold one table [path]"),
]

# (reference file name, text, words): each through `twr simulate --model 3d --ref-file`
PROFILE_FILES = [
    (
        "lift.csv",
        "t_s,speed_m_s,yaw_rate_rad_s\n0,0,0\n1,1,7\n",
        "point 2 (t = 1 s): yaw rate must be in (-6.31746",
    ),
    ("ramp.csv", "t_s,speed_m_s,yaw_rate_rad_s\n0,0,13\n1,2,0\n", "points 1-2: at t = 0.5 s"),
    ("late.csv", "t_s,speed_m_s,yaw_rate_rad_s\n0.5,0,0\n", "the first time must be 0 s"),
    (
        "back.csv",
        "t_s,speed_m_s,yaw_rate_rad_s\n0,0,0\n2,0,0\n1,0,0\n",
        "point 3: times must increase",
    ),
    (
        "fast.csv",
        "t_s,speed_m_s,yaw_rate_rad_s\n0,60,0\n",
        "speed must be in [-50, 50] m/s; got 60",
    ),
    (
        "nan.toml",
        "[profile]\nt_s = [0.0]\nspeed_m_s = [nan]\nyaw_rate_rad_s = [0.0]\n",
        "profile.speed_m_s[0] must be a finite number",
    ),
]

# (robot file text, words): each through `twr params --file` and `twr simulate --file`
ROBOT_FILES = [
    ("robot = 5\n", "robot must be a table"),
    ('[robot]\nbase = "paper"\nM = true\n', "M (body mass, kg)"),
    ('[robot]\nbase = "paper"\nM = "43"\n', "M (body mass, kg)"),
    ('[robot]\nbase = "paper"\nM = 1e-300\n', "M (body mass, kg)"),
    ('[robot]\nbase = "paper"\nl = 1e-300\n', "l (centre-of-mass height"),
    ('[robot]\nbase = "paper"\nM = nan\n', "M (body mass, kg)"),
    ('[robot]\nbase = "paper"\nIp = -1\n', "Ip"),
    ('[robot]\nbase = "paper"\nQ = 1\n', "unknown keys ['Q']"),
    ("[robot]\nM = 40.0\n", "missing keys"),
    ('[robot]\nbase = "moon"\n', "base must be one of"),
    ("[robot]\nM = " + "[" * 3000 + "]" * 3000 + "\n", "not valid TOML"),
    ("[robot\n", "not valid TOML"),
    (b"\xff\xfe[robot]\n", "not UTF-8"),
    ('[robot]\nbase = "paper"\nplant = ["reaction"]\n', "plant must be one of"),
    ('plant = 3\nbase = "paper"\n', "plant must be one of"),
    ('plant = "reaction"\n[robot]\nbase = "paper"\n', "'plant' at the top level beside a [robot]"),
    ('M = 80.0\n[robot]\nbase = "paper"\n', "'M' at the top level beside a [robot]"),
]

P = twr.preset("paper")
GAINS = design_lfb(P, math.radians(70))


def _sim(**kw):
    args = dict(params=P, controller=LQRController.lqr(P), initial_state=[0, 0, 0.1, 0])
    return lambda: twr.simulate(**{**args, "t_final": 1.0, **kw})


# (call, words of the ValueError)
API_CASES = [
    (_sim(dt=True), "dt must be"),
    (_sim(t_final=True), "t_final must be"),
    (_sim(dt=1e-320), "dt = "),
    (_sim(t_final=1e308, dt=1e-10), "dt = 1e-10 s makes t_final / dt"),
    (_sim(dt=0.06), "t_final must be a whole multiple of dt"),
    (_sim(record_every=0), "record_every"),
    (_sim(record_every=True), "record_every"),
    (_sim(speed_ref=math.nan), "speed_ref"),
    (_sim(torque_limit=-1.0), "torque_limit"),
    (_sim(control_period=0.0015), "control_period"),
    (_sim(control_period=1e300), "control_period must be at most t_final = 1 s"),
    (_sim(initial_state=[0, 0, 0.1]), "initial_state"),
    (_sim(method="euler"), "method"),
    (_sim(method="reference", rtol=math.nan), "rtol must be a finite number in [1e-13, 0.1]"),
    (_sim(method="reference", rtol=0.0, atol=0.0), "rtol must be a finite number in"),
    (_sim(method="reference", rtol=-1.0), "rtol must be"),
    (_sim(method="reference", rtol=True), "rtol must be"),
    (_sim(method="reference", atol=-1e-9), "atol must be a finite number in [0, 1]"),
    (_sim(method="reference", atol=math.inf), "atol must be"),
    (_sim(method="reference", engine="c"), "not engine='c' with method='reference'"),
    (_sim(t_final=1e4, dt=1e-7), "record_every = 1 keeps"),
    (lambda: P.replace(M=1e-300), "M (body mass"),
    (lambda: P.replace(l=math.inf), "l (centre-of-mass height"),
    (lambda: P.replace(M=True), "M (body mass"),
    (lambda: LFBController(P, LFBGains(1 + 1e-15, GAINS.kd, GAINS.kv, GAINS.kw)), "k1 must be"),
    (lambda: LQRController.lqr(P, r=1e-300), "LQR weights"),
    (lambda: LQRController.lqr(P, r=math.nan), "R must be"),
    (lambda: SensorModel(seed=-1), "seed"),
    (lambda: SensorModel(seed=True), "seed"),
    (lambda: SensorModel(delay_periods=10**9), "delay_periods must be an integer in [0, 10000]"),
    (lambda: SensorModel(delay_periods=True), "delay_periods must be an integer"),
    (
        lambda: rollout_final(
            np.zeros((2, 2)), params=P, controller=LQRController.lqr(P), t_final=1.0
        ),
        "(N, 4)",
    ),
]


def _check_line(text: str, words: str, typed: str = "") -> None:
    lines = text.strip().splitlines()
    assert len(lines) == 1, text
    assert words in lines[0], lines[0]
    assert "Traceback" not in text
    # NaN is never shown, except where the user typed it and the line quotes it back
    if "nan" not in typed.lower():
        assert not re.search(r"\bnan\b", lines[0], re.IGNORECASE), lines[0]


def _run(argv, capsys) -> tuple[int, str]:
    try:
        code = main(argv)
    except SystemExit as exc:  # argparse's own errors
        code = exc.code
    return code, capsys.readouterr().err


@pytest.mark.parametrize(("argv", "words"), CLI_CASES, ids=[" ".join(c[0][-2:]) for c in CLI_CASES])
def test_a_bad_command_line_is_one_line_naming_the_option(
    capsys, tmp_path, monkeypatch, argv, words
):
    monkeypatch.chdir(tmp_path)
    code, err = _run(argv, capsys)
    assert code == 2, err
    _check_line(err, words, " ".join(argv))


SCENARIOS = [
    ('[run]\ndt_s = "x"\n', "run.dt_s must be a number"),
    ("[run]\nnope = 1\n", "unknown entry run.nope"),
    ("[run]\nt_final_s = -1\n", "run.t_final_s must be a finite number > 0"),
    ("[run]\ndt_s = 0.07\n", "run.t_final_s must be a whole multiple of run.dt_s = 0.07 s"),
    ("[nonsense]\nx = 1\n", "unknown tables ['nonsense']"),
    ("run = 5\n", "run must be a table"),
    ("[quick.run]\nnope = 1\n", "unknown entry quick.run.nope"),
    ('[quick.run]\ndt_s = "x"\n', "quick.run.dt_s must be a number"),
    ("quick = 3\n", "quick must be a table"),
    ("[run]\nt_final_s = nan\n", "run.t_final_s must be a finite number"),
    (b"\xff\xfe[run]\n", "is not UTF-8"),
]


@pytest.mark.parametrize(("text", "words"), SCENARIOS, ids=[w for _, w in SCENARIOS])
def test_a_bad_scenario_file_is_one_line_naming_the_entry(capsys, tmp_path, text, words):
    scenario = tmp_path / "s.toml"
    scenario.write_bytes(text if isinstance(text, bytes) else text.encode())
    code, err = _run(["experiment", "E1", "--quick", "--scenario", str(scenario)], capsys)
    assert code == 2, err
    _check_line(err, words, str(text))  # a nan the file holds may be quoted back
    assert err.count("scenario file") == 1


@pytest.mark.parametrize(("name", "text", "words"), PATH_FILES, ids=[c[0] for c in PATH_FILES])
def test_a_bad_path_file_is_one_line_naming_the_waypoint(capsys, tmp_path, name, text, words):
    path = tmp_path / name
    path.write_text(text)
    code, err = _run(["drive", str(path), "--t-final", "0.1"], capsys)
    assert code == 2, err
    _check_line(err, words, text)
    assert str(path) in err


@pytest.mark.parametrize(
    ("name", "text", "words"), PROFILE_FILES, ids=[c[0] for c in PROFILE_FILES]
)
def test_a_bad_reference_file_is_one_line_naming_the_row(capsys, tmp_path, name, text, words):
    path = tmp_path / name
    path.write_text(text)
    code, err = _run([*SIM3D, "--ref-file", str(path)], capsys)
    assert code == 2, err
    _check_line(err, words, text)
    assert str(path) in err


@pytest.mark.parametrize("command", ["drive", "simulate"])
def test_a_planar_robot_file_is_refused_by_the_turning_commands(capsys, tmp_path, command):
    robot = tmp_path / "robot.toml"
    robot.write_text("[robot]\nM = 40.0\nm = 2.0\nI = 0.1\nIp = 1.0\nl = 0.2\nr = 0.2\n")
    argv = ["drive", "lane-change"] if command == "drive" else SIM3D
    code, err = _run([*argv, "--file", str(robot)], capsys)
    assert code == 2, err
    _check_line(err, "needs the turning parameters ['d', 'Ixx', 'Izz', 'Iwd']")


@pytest.mark.parametrize("command", ["params", "simulate"])
@pytest.mark.parametrize(
    ("text", "words"), ROBOT_FILES, ids=[str(i) for i in range(len(ROBOT_FILES))]
)
def test_a_bad_robot_file_is_one_line_naming_the_field(capsys, tmp_path, command, text, words):
    robot = tmp_path / "robot.toml"
    robot.write_bytes(text if isinstance(text, bytes) else text.encode())
    argv = ["params", "--file", str(robot)] if command == "params" else [*SIM, "--file", str(robot)]
    code, err = _run(argv, capsys)
    assert code == 2, err
    _check_line(err, words, str(text))
    assert str(robot) in err


@pytest.mark.parametrize(("call", "words"), API_CASES, ids=[c[1] for c in API_CASES])
def test_a_bad_api_call_is_a_value_error_naming_the_field(call, words):
    with pytest.raises(ValueError) as err:
        call()
    _check_line(str(err.value), words, "nan" if "nan" in str(err.value).lower() else "")


@pytest.mark.parametrize(
    ("argv", "words"),
    [
        ([*SIM, "--dt", "0.06"], "--t-final must be a whole multiple"),
        (["params", "--file", "/proc/self/status/x"], "robot file /proc/self/status/x"),
        ([*LQR, "--r", "1e-300"], "--r 1e-300"),
    ],
)
def test_a_few_cases_through_the_installed_command(tmp_path, argv, words):
    """The same checks on a real process: exit status, stderr, nothing on stdout."""
    done = subprocess.run(
        [sys.executable, "-m", "twr", *argv], capture_output=True, text=True, cwd=tmp_path
    )
    assert done.returncode == 2, done.stderr
    _check_line(done.stderr, words, " ".join(argv))
    assert done.stdout == ""


def _damaged_run(tmp_path, damage: str):
    """A run folder of twr simulate --out whose trajectory.npz is damaged."""
    run = tmp_path / "run"
    assert main([*SIM[:-1], "0.2", "--out", str(run)]) == 0
    path = run / "trajectory.npz"
    if damage == "empty":
        path.write_bytes(b"")
    elif damage == "truncated":
        path.write_bytes(path.read_bytes()[:100])
    elif damage == "a folder":
        path.unlink()
        path.mkdir()
    else:
        with np.load(path) as data:
            arrays = {k: data[k] for k in data.files}
        if damage == "nan time":
            arrays["t"] = arrays["t"].copy()
            arrays["t"][3] = np.nan
        elif damage == "wrong shape":
            arrays["state"] = arrays["state"][:, :3]
        else:  # "pickled"
            arrays["meta_keys"] = np.array([object()], dtype=object)
        np.savez(path, **arrays)
    return run


@pytest.mark.parametrize(
    "damage", ["empty", "truncated", "a folder", "nan time", "wrong shape", "pickled"]
)
def test_animate_refuses_a_damaged_run_in_one_line(capsys, tmp_path, damage):
    run = _damaged_run(tmp_path, damage)
    capsys.readouterr()
    code, err = _run(["animate", str(run), "--out", str(tmp_path / "a.gif")], capsys)
    assert code == 2, err
    _check_line(err, f"RUN_DIR {run}")
    assert not (tmp_path / "a.gif").exists()


@pytest.mark.parametrize(("option", "value"), [("--fps", "1e-320"), ("--speed", "1e-320"),
                                               ("--fps", "0.01"), ("--speed", "1e-9")])  # fmt: skip
def test_animate_refuses_a_tiny_rate_naming_it(capsys, tmp_path, option, value):
    run = _damaged_run(tmp_path, "none")
    capsys.readouterr()
    code, err = _run(["animate", str(run), "--out", str(tmp_path / "a.gif"), option, value], capsys)
    assert code == 2, err
    _check_line(err, f"{option} must be in [")


@pytest.mark.parametrize(
    ("experiment", "text", "words"),
    [
        ("C2", "[sweep]\npitch_step_deg = 0.0\n", "sweep.pitch_step_deg must be a number > 0"),
        ("C2", "[sweep]\npitch_step_deg = -2.0\n", "sweep.pitch_step_deg must be a number > 0"),
        ("S", "[grid]\nn_pitch = 1000000000\n", "grid.n_pitch must be an integer in [1, 4500]"),
        ("S", "[grid]\nn_pitch = 0\n", "grid.n_pitch must be an integer in"),
        ("S", "[grid]\nn_pitch = 4.5\n", "grid.n_pitch must be an integer in"),
    ],
)
def test_a_scenario_count_or_step_out_of_range_is_refused(
    capsys, tmp_path, experiment, text, words
):
    """A step of 0 never ends a range (numpy: "arange: cannot compute length") and a count of
    1e9 allocates without bound: both refused naming the entry."""
    scenario = tmp_path / "s.toml"
    scenario.write_text(text)
    code, err = _run(["experiment", experiment, "--quick", "--scenario", str(scenario)], capsys)
    assert code == 2, err
    _check_line(err, words)
