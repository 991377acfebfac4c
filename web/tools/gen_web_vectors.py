"""Write the test vectors of the page's own logic (web/test/vectors/web.json) from the Python
library, the oracle: derived groups, LFB gain design and region levels, LQR gains for several
weights and robots, the control laws at sampled states, and short closed-loop trajectories;
for the reaction plant the same from ``reaction_vectors.py`` (key ``reaction``); noisy,
delayed and estimated runs with the numbers they drew from ``feedback_vectors.py`` (key
``feedback``).

The page's unit tests read this file; ``--check`` regenerates it in memory and fails when the
committed file has drifted from what the library now computes.

It also writes the page's generated sources: ``web/src/js/generated.js`` (the page's defaults,
taken from the library in :func:`page_defaults`, and the layout of the wasm argument array of
``web_abi.py``) and ``web/wasm/twr_web_io.h`` (the same layout for the C glue).

Usage: python web/tools/gen_web_vectors.py [--check] [--out PATH]
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import math
import re
import sys
from pathlib import Path

import numpy as np
import scipy.linalg

from twr.controllers import LFBController, LFBGains, LQRController
from twr.controllers.lfb import (
    DEFAULT_SINGULAR_GUARD,
    V0,
    V1,
    certified_tilt,
    omega0_level,
    omega1_level,
)
from twr.controllers.lqr import reduced_linearisation
from twr.design import (
    DEFAULT_REACTION_THETA_TILDE_DEG,
    DEFAULT_THETA_TILDE_DEG,
    design_lfb,
    lfb_poles,
    lqr_default_weights,
)
from twr.params import PRESETS, RobotParams
from twr.plants.model import linearise
from twr.sim.simulate import simulate

WEB = Path(__file__).resolve().parent.parent


def _load(name: str):
    """A module beside this file (loaded by path: this script is also imported by the tests)."""
    spec = importlib.util.spec_from_file_location(name, Path(__file__).with_name(f"{name}.py"))
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module  # the siblings import each other by name (vector_io)
    spec.loader.exec_module(module)
    return module


vector_io = _load("vector_io")
floats, random_states = vector_io.floats, vector_io.random_states
web_abi = _load("web_abi")
reaction_vectors = _load("reaction_vectors")
feedback_vectors = _load("feedback_vectors")
DEFAULT_OUT = WEB / "test" / "vectors" / "web.json"
#: The generated sources of the page: its defaults and the wasm argument layout.
GENERATED_JS = WEB / "src" / "js" / "generated.js"
GENERATED_H = WEB / "wasm" / "twr_web_io.h"
TWR_H = WEB.parent / "csrc" / "include" / "twr" / "twr.h"

#: A second robot far from the paper's, so that the tests do not only see one set of numbers.
SMALL_ROBOT = RobotParams(M=1.2, m=0.3, I=0.002, Ip=0.01, l=0.08, r=0.04, g=9.81)

LQR_WEIGHTS = [
    ((1.0, 100.0, 1.0), 1e-2),
    ((1.0, 1.0, 1.0), 1.0),
    ((10.0, 1000.0, 10.0), 1e-3),
    ((0.0, 50.0, 0.5), 0.1),
    ((100.0, 1.0, 0.0), 10.0),
]

THETA_TILDES_DEG = (20.0, 45.0, 60.0, 70.0, 80.0, 86.0, 89.0)


#: An LQR gain counts as stabilising when its slowest closed-loop pole is left of
#: -LQR_STABLE_MARGIN times the fastest one's size: a pole at -1e-17 with Q speed = 0 is the
#: rounding of a pole at 0 (the speed is then not weighed), not a stable mode.
LQR_STABLE_MARGIN = 1e-12


def page_defaults() -> dict:
    """The page's defaults, taken from the library in this one place: the certified tilt of
    the LFB on each plant and its gain preset, the robot, the singular guard. The page's plant
    is ``paper`` (its robot is the preset or the preset with fields changed, like the CLI's
    options, which stay on the paper plant; only robot files default to ``reaction``). The
    default LQR weights are
    twr.design.lqr_default_weights of the page's robot (lqr.js defaultLqrWeights, checked on
    every robot of the vectors)."""
    return {
        "theta_tilde_deg": DEFAULT_THETA_TILDE_DEG,
        "reaction_theta_tilde_deg": DEFAULT_REACTION_THETA_TILDE_DEG,
        "plant": "paper",
        # the page designs its gains with twr.design.design_lfb (the CLI's --gains designed)
        "gains": "designed",
        "robot": PRESETS["paper"].to_dict(),
        # the page's robot presets (twr --preset)
        "presets": {name: PRESETS[name].to_dict() for name in ("paper", "hobby")},
        "singular_guard": DEFAULT_SINGULAR_GUARD,
        "lqr_stable_margin": LQR_STABLE_MARGIN,
        # the feedback path: instruments and estimator settings (feedback_vectors.py)
        **feedback_vectors.page_settings(),
    }


def generated_js() -> str:
    """web/src/js/generated.js: the defaults and the wasm argument layout."""
    return (
        "// Written by web/tools/gen_web_vectors.py from the twr library and web_abi.py; do not\n"
        "// edit. `make -C web vectors` rewrites it, `check-vectors` fails when it drifts.\n\n"
        "/** Defaults of the page from the Python library (twr.design, twr.params, the LQR). */\n"
        f"export const DEFAULTS = Object.freeze({json.dumps(page_defaults())});\n\n"
        "/** Index of each slot of the wasm argument array web_io() (web/wasm/twr_web_io.h). */\n"
        f"export const IO = Object.freeze({json.dumps(web_abi.js_layout())});\n"
    )


def error_codes() -> dict:
    """The library's error codes (enum twr_error of twr.h): name -> value."""
    body = re.search(r"enum twr_error\s*\{(.*?)\}", TWR_H.read_text(), re.S).group(1)
    return {k: int(v) for k, v in re.findall(r"(TWR_\w+)\s*=\s*(-?\d+)", body)}


def robot_entry(name: str, p: RobotParams) -> dict:
    A, B = linearise(p)
    q, r = lqr_default_weights(p)
    return {
        "name": name,
        "params": p.to_dict(),
        "derived": p.derived(),
        "A": [floats(row) for row in A],
        "B": floats(B),
        "lqr_default": {"q": floats(q), "r": float(r)},
    }


def lfb_design_entries(p: RobotParams) -> list:
    out = []
    for tt in THETA_TILDES_DEG:
        for kv in (1.0, 2.5):
            g = design_lfb(p, math.radians(tt), kv=kv)
            poles = lfb_poles(p, g)
            out.append(
                {
                    "theta_tilde_deg": tt,
                    "kv": kv,
                    "k1": g.k1,
                    "kd": g.kd,
                    "kw": g.kw,
                    "omega0_level": omega0_level(g.k1, p.a),
                    "omega1_level": omega1_level(g, p.a),
                    "poles_re": floats(np.sort_complex(poles).real),
                    "poles_im": floats(np.sort_complex(poles).imag),
                }
            )
    return out


def lqr_entries(p: RobotParams) -> list:
    out = []
    for q, r in LQR_WEIGHTS:
        ctrl = LQRController.lqr(p, q=q, r=r)
        eig = np.sort_complex(ctrl.closed_loop_eigenvalues())
        out.append(
            {
                "q": list(q),
                "r": r,
                "K": floats(ctrl.K),
                "P": [floats(row) for row in ctrl.P],
                "eig_re": floats(eig.real),
                "eig_im": floats(eig.imag),
            }
        )
    return out


def law_entries(p: RobotParams, rng: np.random.Generator) -> dict:
    gains = [design_lfb(p, math.radians(70.0)), LFBGains(k1=1.5, kd=0.7, kv=1.3, kw=0.2)]
    lqr = LQRController.lqr(p)
    states, speed_refs = random_states(p, rng, 40, 1.4)
    lfb = []
    for g in gains:
        ctrl = LFBController(p, g)
        tt = g.theta_tilde
        # states at and around the singularity |theta| = theta_tilde
        near = np.array(
            [
                [0.0, 0.1, tt, 0.2],
                [0.0, 0.1, -tt, 0.2],
                [0.0, 0.0, tt * (1 - 2e-4), 0.0],
                [0.0, 0.0, tt * 0.98, 0.0],
            ]
        )
        s = np.vstack([states, near])
        refs = np.concatenate([speed_refs, np.zeros(len(near))])
        out = [ctrl(s[i], refs[i]) for i in range(len(s))]
        qp = s[:, 1] / p.speed_scale
        thp = s[:, 3] * p.time_scale
        lfb.append(
            {
                "gains": {"k1": g.k1, "kd": g.kd, "kv": g.kv, "kw": g.kw},
                "states": [floats(x) for x in s],
                "speed_ref": floats(refs),
                "torque": [float(o.torque) for o in out],
                "status": [int(o.status) for o in out],
                "V0": floats(V0(s[:, 2], thp, g.k1, p.a)),
                "V1": [
                    float(V1(qp[i], s[i, 2], thp[i], g, p.a, refs[i] / p.speed_scale))
                    for i in range(len(s))
                ],
                "in_region": [bool(ctrl.in_region(s[i], refs[i])) for i in range(len(s))],
            }
        )
    lqr_out = [float(lqr(states[i], speed_refs[i]).torque) for i in range(len(states))]
    return {
        "lfb": lfb,
        "lqr": {
            "K": floats(lqr.K),
            "states": [floats(x) for x in states],
            "speed_ref": floats(speed_refs),
            "torque": lqr_out,
        },
    }


def trajectory_entries(p: RobotParams) -> list:
    lfb70 = LFBController(p, design_lfb(p, math.radians(70.0)))
    lqr = LQRController.lqr(p)
    cases = [
        ("lfb continuous from 30 deg", lfb70, [0, 0, math.radians(30), 0], {}),
        (
            "lfb 200 Hz, torque limit 40 N m, speed ref 0.5",
            lfb70,
            [0, 0.2, math.radians(20), -0.3],
            {"control_period": 5e-3, "torque_limit": 40.0, "speed_ref": 0.5},
        ),
        ("lqr continuous from 30 deg", lqr, [0, 0, math.radians(30), 0], {}),
        (
            "lqr 100 Hz, torque limit 60 N m, speed ref -0.7",
            lqr,
            [0.1, 0, math.radians(-25), 0.5],
            {"control_period": 1e-2, "torque_limit": 60.0, "speed_ref": -0.7},
        ),
        (
            "lqr falls from 60 deg at 50 N m",
            lqr,
            [0, 0, math.radians(60), 0],
            {"torque_limit": 50.0},
        ),
        ("lfb reaches its singularity", lfb70, [0, 0, math.radians(60), 5.0], {}),
        ("lfb falls from 50 deg at 8 rad/s", lfb70, [0, 0, math.radians(50), 8.0], {}),
    ]
    out = []
    for name, ctrl, x0, kw in cases:
        # engine="numpy": the readable reference, not the C engine the page also runs
        tr = simulate(
            params=p,
            controller=ctrl,
            initial_state=x0,
            t_final=1.5,
            dt=1e-3,
            record_every=10,
            engine="numpy",
            **kw,
        )
        rows = [floats(s) if np.all(np.isfinite(s)) else None for s in tr.state]
        out.append(
            {
                "name": name,
                "controller": "lfb" if ctrl is lfb70 else "lqr",
                "initial_state": floats(x0),
                "dt": 1e-3,
                "record_every": 10,
                "t_final": 1.5,
                "speed_ref": kw.get("speed_ref", 0.0),
                "torque_limit": kw.get("torque_limit"),
                "control_period": kw.get("control_period"),
                "status": int(tr.status),
                "end_time": float(tr.end_time),
                "t": floats(tr.t),
                "state": rows,
                "torque": [float(v) if math.isfinite(v) else None for v in tr.torque],
            }
        )
    return out


#: Robots at the ends of the page's ranges, for the LQR sweep (issue: the page refused weights
#: for which python-control finds a gain).
EXTREME_ROBOTS = {
    "tiny": RobotParams(M=1.01e-3, m=1e-3, I=1e-9, Ip=1e-9, l=1.01e-3, r=1.01e-3, g=9.81),
    "huge": RobotParams(M=1e4, m=1e4, I=1e3, Ip=1e4, l=100.0, r=10.0, g=9.81),
    "light body, heavy wheels": RobotParams(M=0.1, m=100.0, I=10.0, Ip=1e-4, l=0.05, r=0.5, g=9.81),
}

#: Weights at the ends of the page's ranges: Q entries in [0, 1e8], R in (0, 1e8].
EXTREME_WEIGHTS = [
    ((1.0, 100.0, 1.0), 1e8),
    ((1.0, 100.0, 1.0), 1e-8),
    ((1.0, 100.0, 1.0), 1e-2),
    ((1e8, 1e8, 1e8), 1e-8),
    ((1e-8, 1e-8, 1e-8), 1e8),
    ((1e8, 0.0, 0.0), 1e8),
    ((0.0, 100.0, 1.0), 1e-2),
    ((0.0, 0.0, 0.0), 1.0),
]


def normalised_lqr(p: RobotParams, q, r) -> np.ndarray | None:
    """The LQR gain (N s, N m/rad, N m s/rad) from scipy's CARE solver in the robot's own units
    (speed sqrt(g l), time sqrt(l/g), torque M g r, R scaled to 1), where robots of every size
    are alike: the reference for badly scaled cases, or None when no stabilising gain results."""
    A, B = reduced_linearisation(p)
    S = np.diag([p.speed_scale, 1.0, 1.0 / p.time_scale])
    T, U = p.time_scale, p.torque_scale
    Rn = r * U * U
    An = T * np.linalg.solve(S, A @ S)
    Bn = T * U * np.linalg.solve(S, np.reshape(B, (3, 1)))
    Qn = S @ np.diag(q) @ S / Rn
    try:
        Pn = scipy.linalg.solve_continuous_are(An, Bn, Qn, np.eye(1))
    except (ValueError, np.linalg.LinAlgError):
        return None
    K = (U * (Bn.T @ Pn) @ np.linalg.inv(S)).ravel()
    eig = np.linalg.eigvals(A - np.reshape(B, (3, 1)) @ K[None, :])
    if not (np.all(np.isfinite(K)) and np.all(eig.real < -LQR_STABLE_MARGIN * np.max(np.abs(eig)))):
        return None
    return K


def lqr_sweep_entries() -> list:
    """python-control's answer (K and the poles, or that it found no stabilising gain) for the
    extreme weights on the paper's robot and the extreme robots, and the reference gain of
    :func:`normalised_lqr`."""
    out = []
    robots = {"paper": PRESETS["paper"], **EXTREME_ROBOTS}
    for name, p in robots.items():
        for q, r in EXTREME_WEIGHTS:
            entry = {"robot": name, "params": p.to_dict(), "q": list(q), "r": r}
            try:
                ctrl = LQRController.lqr(p, q=q, r=r)
                eig = np.sort_complex(ctrl.closed_loop_eigenvalues())
                margin = LQR_STABLE_MARGIN * np.max(np.abs(eig))
                ok = bool(np.all(np.isfinite(ctrl.K)) and np.all(eig.real < -margin))
            except (ValueError, np.linalg.LinAlgError, ArithmeticError):
                ok = False
            entry["ok"] = ok
            if ok:
                entry.update(K=floats(ctrl.K), eig_re=floats(eig.real), eig_im=floats(eig.imag))
            ref = normalised_lqr(p, q, r)
            entry["reference_ok"] = ref is not None
            if ref is not None:
                entry["K_reference"] = floats(ref)
            out.append(entry)
    return out


def region_grid_entries() -> list:
    """V0 and V1 of the Python library on (theta, thetadot) grids at a few speed errors, with
    the levels: the page's drawn Omega_0 and Omega_1 slices must enclose the same points."""
    out = []
    cases = [("paper", PRESETS["paper"], 70.0), ("small", SMALL_ROBOT, 86.0)]
    for name, p, tt_deg in cases:
        g = design_lfb(p, math.radians(tt_deg))
        tt = g.theta_tilde  # the grid straddles the band between the certified tilt and it
        level0 = omega0_level(g.k1, p.a)
        level1 = omega1_level(g, p.a)
        # the largest |theta'| on the Omega_0 boundary is at theta = 0: sqrt(2 level0 / (k1 - 1))
        rate_max = math.sqrt(2 * level0 / (g.k1 - 1)) / p.time_scale
        theta = np.linspace(-1.05 * tt, 1.05 * tt, 29)
        rate = np.linspace(-1.3 * rate_max, 1.3 * rate_max, 27)
        th, rt = (a.ravel() for a in np.meshgrid(theta, rate))
        thp = rt * p.time_scale
        slices = []
        for e in (0.0, 0.3, -0.8):
            v1 = V1(e, th, thp, g, p.a, 0.0)
            slices.append({"speed_error": e, "V1": floats(v1)})
        out.append(
            {
                "robot": name,
                "params": p.to_dict(),
                "gains": {"k1": g.k1, "kd": g.kd, "kv": g.kv, "kw": g.kw},
                "certified_tilt_rad": certified_tilt(g.k1),
                "omega0_level": level0,
                "omega1_level": level1,
                "theta": floats(th),
                "thetadot": floats(rt),
                "V0": floats(V0(th, thp, g.k1, p.a)),
                "slices": slices,
            }
        )
    return out


def generate() -> dict:
    rng = np.random.default_rng(20240605)
    paper = PRESETS["paper"]
    return {
        "about": "Written by web/tools/gen_web_vectors.py from the twr Python library; do not "
        "edit. SI units unless a key says otherwise.",
        "field_specs": {
            k: {
                "unit": v["unit"],
                "doc": v["doc"],
                "low": v["low"],
                "high": v["high"] if math.isfinite(v["high"]) else None,
            }
            for k, v in RobotParams.field_specs().items()
        },
        "robots": [robot_entry("paper", paper), robot_entry("small", SMALL_ROBOT)],
        "lfb_design": {
            "paper": lfb_design_entries(paper),
            "small": lfb_design_entries(SMALL_ROBOT),
        },
        "lqr": {"paper": lqr_entries(paper), "small": lqr_entries(SMALL_ROBOT)},
        "laws": {"paper": law_entries(paper, rng), "small": law_entries(SMALL_ROBOT, rng)},
        "trajectories": {"paper": trajectory_entries(paper)},
        "lqr_sweep": lqr_sweep_entries(),
        "region_grids": region_grid_entries(),
        "reaction": reaction_vectors.generate(
            {"paper": paper, "small": SMALL_ROBOT}, LQR_WEIGHTS, np.random.default_rng(20261216)
        ),
        "feedback": feedback_vectors.generate(
            {"paper": paper, "small": SMALL_ROBOT, "hobby": PRESETS["hobby"]}
        ),
        "error_codes": error_codes(),
        "io_size": web_abi.SIZE,
    }


def dumps(data: dict) -> str:
    return json.dumps(data, indent=1, allow_nan=False) + "\n"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=DEFAULT_OUT)
    ap.add_argument(
        "--check", action="store_true", help="fail when the file differs from a fresh regeneration"
    )
    args = ap.parse_args(argv)
    files = outputs(args.out)
    if args.check:
        stale = stale_files(files)
        for path in stale:
            for problem in drift_of(path, files[path])[:20]:
                print(f"  {problem}", file=sys.stderr)
            print(f"{path} is stale: run python web/tools/gen_web_vectors.py", file=sys.stderr)
        if not stale:
            print(f"{', '.join(str(p) for p in files)} are up to date")
        return 1 if stale else 0
    for path, text in files.items():
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
        print(f"wrote {path}")
    return 0


def outputs(vectors: Path = DEFAULT_OUT) -> dict[Path, str]:
    """Every file this script writes, with its fresh text."""
    return {
        vectors: dumps(generate()),
        GENERATED_JS: generated_js(),
        GENERATED_H: web_abi.c_header(),
    }


#: The entries of web.json computed through LAPACK (python-control's Riccati solutions and
#: poles, the Kalman designs' expm and discrete Riccati equation) and the runs and torques
#: computed with them: their last digits follow the processor's BLAS kernels, so a fresh
#: regeneration is compared to these tolerances (tests/tolerances.py); the rest bit for bit.
LAPACK_ENTRIES = [
    ("lqr_sweep*", "EXTREME_LQR_REGENERATION"),
    ("feedback.kalman[].K", "KALMAN_REGENERATION"),
    ("feedback.kalman[].P", "KALMAN_REGENERATION"),
    ("feedback.*", "LAPACK_REGENERATION"),
    ("lqr.*", "LAPACK_REGENERATION"),
    ("laws.*.lqr.*", "LAPACK_REGENERATION"),
    ("reaction.robots.*.lqr*", "LAPACK_REGENERATION"),
    ("reaction.robots.*.trajectories*", "LAPACK_REGENERATION"),
    ("trajectories.*", "LAPACK_REGENERATION"),
]


def stale_files(files: dict[Path, str]) -> list[Path]:
    """The files that differ from their fresh text: the generated sources bit for bit, the
    vectors' JSON with LAPACK's entries to their tolerance (``LAPACK_ENTRIES``)."""
    return [p for p, text in files.items() if drift_of(p, text)]


def drift_of(path: Path, text: str) -> list[str]:
    """What moved in the committed ``path`` against its fresh ``text`` (empty: up to date)."""
    if not path.exists():
        return [f"{path} is missing"]
    committed = path.read_text()
    if committed == text:
        return []
    if path.suffix != ".json":
        return [f"{path} differs"]
    tolerance_of = vector_io.tolerance_table(LAPACK_ENTRIES)
    return vector_io.drift(json.loads(committed), json.loads(text), tolerance_of)


if __name__ == "__main__":
    sys.exit(main())
