"""The bad-input corpus of the Python API and the Gym environment, generated from the
signatures: every parameter annotated as a number (float or int) of the public functions
below is given NaN, +-inf, 0, -1, 1e308, 1e-320, True and a string, the others at a valid
value. The call either works or raises a one-line ValueError naming the parameter; any other
exception (a TypeError, an OverflowError, numpy's words) or a hang is a failure. A parameter
added to these functions is probed the day it is added."""

from __future__ import annotations

import functools
import importlib.util
import inspect
import math
import re
import tempfile

import numpy as np
import pytest

import twr
import twr.interop.gym
from tools import require_tool
from twr.analysis.region import empirical_roa, level_set_grid
from twr.controllers.lfb_reaction import design_lfb_reaction
from twr.controllers.lfb_turning import LFBTurningController
from twr.controllers.lqr_turning import LQRTurningController
from twr.design import design_lfb, lfb_turning
from twr.firmware.sil import sil_simulate
from twr.firmware.sil_process import TimeLimits
from twr.interop.gym import BalanceEnv, BalanceVectorEnv
from twr.interop.sweep import parse_spec, run_rows, run_sweep
from twr.sim import mujoco as mujoco_sim
from twr.sim.c import binding
from twr.sim.drive import drive_loop
from twr.sim.paths import builtin_path
from twr.sim.pursuit import PurePursuit, pursuit_for_robot
from twr.sim.references import ConstantReference
from twr.sim.turning_loop import TurningLoop

P = twr.preset("paper")
LQR = twr.LQRController.lqr(P)
PROBES = (math.nan, math.inf, -math.inf, 0, -1, 1e308, 1e-320, True, "1")

#: name -> (function, valid keywords it needs). Positional parameters are given by name.
FUNCTIONS = {
    "simulate": (twr.simulate, {"params": P, "controller": LQR,
                                "initial_state": [0, 0, 0.1, 0], "t_final": 0.05}),
    "BalanceEnv": (BalanceEnv, {}),
    "BalanceVectorEnv": (BalanceVectorEnv, {"num_envs": 2}),
    "SensorModel": (twr.hardware.sensing.SensorModel, {}),
    "TimeLimits": (TimeLimits, {}),
    "LQRController.lqr": (twr.LQRController.lqr, {"params": P}),
    "design_lfb": (design_lfb, {"params": P, "theta_tilde": 1.0}),
}  # fmt: skip
START = np.array([[0.0, 0.0, 0.1, 0.0]])
LFB = twr.LFBController(P, design_lfb(P, math.radians(70)))
SPEC = parse_spec(
    "[sweep]\nt_final_s = 0.05\ndt_s = 0.001\n[grid]\ntheta_tilde_deg = [60.0]\n"
    "pitch0_deg = [5.0]\n"
)
FUNCTIONS.update({
    "empirical_roa": (empirical_roa, {"params": P, "controller": LQR, "theta_deg": [5.0],
                                      "rate_deg_s": [0.0], "t_final": 0.05, "dt": 0.001}),
    "level_set_grid": (level_set_grid, {"params": P, "lfb": LFB, "theta_deg": [5.0],
                                        "rate_deg_s": [0.0]}),
    "rollout_final": (binding.rollout_final, {"x0": START, "params": P, "controller": LQR,
                                              "t_final": 0.05}),
    "rk4_batch": (binding.rk4_batch, {"x0": START, "dt": 0.001, "n_steps": 10,
                                      "record_every": 1, "params": P, "controller": LQR,
                                      "speed_ref": 0.0, "torque_limit": None,
                                      "hold_steps": 1, "fall_angle": math.pi / 2}),
    "run_rows": (run_rows, {"spec": SPEC, "rows": np.arange(1)}),
    "run_sweep": (run_sweep, {"spec": SPEC, "progress": False}),
    "sil_simulate": (sil_simulate, {"initial_state": [0, 0, 0.1, 0], "t_final": 0.02,
                                    "control_period": 0.005}),
})  # fmt: skip
GAINS = design_lfb(P, math.radians(70))
FUNCTIONS.update({
    "RobotParams": (twr.RobotParams, P.to_dict()),
    "LFBGains": (twr.LFBGains, {"k1": GAINS.k1, "kd": GAINS.kd, "kv": GAINS.kv, "kw": GAINS.kw}),
    "LFBController": (twr.LFBController, {"params": P, "gains": GAINS}),
    "LoopSpec": (twr.LoopSpec, {"params": P, "controller": LQR, "t_final": 0.05}),
    "design_lfb_reaction": (design_lfb_reaction, {"params": P, "theta_tilde_rad": 1.2}),
    "LFBController.in_region": (LFB.in_region, {"state": [0, 0, 0.1, 0]}),
})  # fmt: skip
TURNING_LAW = lfb_turning(P)
EIGHT = builtin_path("figure-eight")
FUNCTIONS.update({
    "TurningLoop": (TurningLoop, {"params": P, "controller": TURNING_LAW, "t_final": 0.05}),
    "ConstantReference": (ConstantReference, {}),
    "PurePursuit": (PurePursuit, {"path": EIGHT, "speed": 0.5, "lookahead": 0.5,
                                  "max_lateral_acceleration": 1.0}),
    "pursuit_for_robot": (pursuit_for_robot, {"path": EIGHT, "params": P, "speed": 0.5}),
    "drive_loop": (drive_loop, {"params": P, "controller": TURNING_LAW, "path": EIGHT,
                                "speed": 0.5}),
    "LFBTurningController": (LFBTurningController, {"params": P, "gains": TURNING_LAW.gains,
                                                    "yaw_gain": 5.0}),
    "LQRTurningController.lqr": (LQRTurningController.lqr, {"params": P, "q": (1, 1, 1, 1),
                                                            "r": 1.0}),
})  # fmt: skip
#: The numbers of functions whose signature does not annotate them (libtwr's binding).
UNANNOTATED = {
    "rk4_batch": ("dt", "n_steps", "record_every", "speed_ref", "torque_limit", "hold_steps",
                  "fall_angle"),
}  # fmt: skip
if importlib.util.find_spec("mujoco") is not None:  # the mujoco extra
    MUJOCO = {"params": P, "plant": "reaction", "mu": 1.0, "initial_state": [0, 0, 0.1, 0],
              "t_final": 0.02, "controller": LQR}  # fmt: skip
    FUNCTIONS["mujoco_sim.run"] = (mujoco_sim.run, MUJOCO)
#: Numbers whose signature does not say so (Gymnasium's **kwargs of the environments).
EXTRA = {
    "BalanceEnv": inspect.signature(twr.interop.gym.make_config).parameters,
    "BalanceVectorEnv": {
        **inspect.signature(twr.interop.gym.make_config).parameters,
        **inspect.signature(BalanceVectorEnv).parameters,
    },
}


def _numbers(name, function):
    yield from UNANNOTATED.get(name, ())
    params = dict(EXTRA.get(name, {})) or dict(inspect.signature(function).parameters)
    for key, p in params.items():
        annotation = str(p.annotation)
        if re.search(r"\b(float|int)\b", annotation) and "tuple" not in annotation:
            yield key


CASES = [
    (name, key, value)
    for name, (function, _) in FUNCTIONS.items()
    for key in _numbers(name, function)
    for value in PROBES
]


def test_the_corpus_reaches_the_parameters():
    probed = {(n, k) for n, k, _ in CASES}
    assert {("simulate", "rtol"), ("simulate", "dt"), ("BalanceEnv", "control_rate")} <= probed
    assert ("BalanceVectorEnv", "num_envs") in probed and ("SensorModel", "delay_periods") in probed
    newer = {("rk4_batch", "hold_steps"), ("rollout_final", "control_period"),
             ("empirical_roa", "t_final"), ("level_set_grid", "speed_ref"),
             ("sil_simulate", "dt"), ("run_sweep", "workers"), ("run_rows", "threads")}  # fmt: skip
    assert newer <= probed


@functools.cache
def _sil_folder() -> str:
    """An export of the LQR at 200 Hz, for sil_simulate's probes (built once)."""
    require_tool("cc", "apt-get install gcc")
    from twr.cli import main

    folder = tempfile.mkdtemp(prefix="twr-sil-probe-") + "/export"
    argv = ["export-c", "--controller", "lqr", "--control-period", "0.005", "--out", folder]
    assert main(argv) == 0
    return folder


def _call(name, key, value):
    function, base = FUNCTIONS[name]
    if name == "sil_simulate":
        base = {**base, "folder": _sil_folder()}
    if name == "run_sweep":  # a call that is taken writes its folder: a fresh one each time
        with tempfile.TemporaryDirectory() as out:
            function(**{**base, "out": f"{out}/sweep", key: value})
        return
    result = function(**{**base, key: value})
    if isinstance(result, BalanceEnv | BalanceVectorEnv):  # an environment steps too
        result.reset(seed=0)
        n = getattr(result, "num_envs", 1)
        result.step(np.zeros((n, 1)) if n > 1 else np.zeros(1))


@pytest.mark.parametrize(("name", "key", "value"), CASES,
                         ids=[f"{n} {k}={v!r}" for n, k, v in CASES])  # fmt: skip
def test_every_numeric_parameter_takes_a_bad_value_in_one_line(name, key, value):
    try:
        _call(name, key, value)
    except ValueError as exc:
        text = str(exc)
        assert len(text.strip().splitlines()) == 1, text
        # the parameter by its name (theta_tilde for theta_tilde_rad: its unit is in the text)
        named = key.removesuffix("_rad").removesuffix("_deg")
        assert named in text or named.replace("_", " ") in text or "R must" in text, text
    except Exception as exc:  # noqa: BLE001 (what this test looks for)
        pytest.fail(f"{name}({key}={value!r}) raised {type(exc).__name__}: {exc}")
    else:
        bad = (
            value is True
            or isinstance(value, str)
            or (isinstance(value, float) and not math.isfinite(value))
        )
        assert not bad, f"{name} took {key}={value!r}"
