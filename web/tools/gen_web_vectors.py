"""Write the test vectors of the page's own logic (web/test/vectors/web.json) from the Python
library, the oracle: derived groups, LFB gain design and region levels, LQR gains for several
weights and robots, the control laws at sampled states, and short closed-loop trajectories.

The page's unit tests read this file; ``--check`` regenerates it in memory and fails when the
committed file has drifted from what the library now computes.

Usage: python web/tools/gen_web_vectors.py [--check] [--out PATH]
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np

from twr.controllers import LFBController, LFBGains, LQRController
from twr.controllers.lfb import V0, V1, omega0_level, omega1_level
from twr.design import design_lfb, lfb_poles
from twr.model import linearise
from twr.params import PRESETS, RobotParams
from twr.simulate import simulate

DEFAULT_OUT = Path(__file__).resolve().parent.parent / "test" / "vectors" / "web.json"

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


def floats(a) -> list:
    return [float(v) for v in np.asarray(a, dtype=float).reshape(-1)]


def robot_entry(name: str, p: RobotParams) -> dict:
    A, B = linearise(p)
    return {
        "name": name,
        "params": p.to_dict(),
        "derived": p.derived(),
        "A": [floats(row) for row in A],
        "B": floats(B),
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
    n = 40
    states = np.column_stack(
        [
            rng.uniform(-1, 1, n),
            rng.uniform(-2, 2, n) * p.speed_scale,
            rng.uniform(-1.4, 1.4, n),
            rng.uniform(-3, 3, n) / p.time_scale,
        ]
    )
    speed_refs = rng.choice([0.0, 0.4, -1.0], n)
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
    lqr_out = [float(lqr(states[i], speed_refs[i]).torque) for i in range(n)]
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
    text = dumps(generate())
    if args.check:
        old = args.out.read_text() if args.out.exists() else ""
        if old != text:
            print(f"{args.out} is stale: run python web/tools/gen_web_vectors.py", file=sys.stderr)
            return 1
        print(f"{args.out} is up to date")
        return 0
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(text)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
