"""Time at which the pitch returns for good within a band of the upright, from the Python
library's own simulation (twr.simulate), for a scenario given as JSON: the reference that the
page's end-to-end test compares the page against.

Input (argv[1], JSON): {"params": {M, m, I, Ip, l, r, g}, "lfb": {k1, kd, kv, kw},
"lqr": {"q": [Q1, Q2, Q3], "r": R}, "x0": [x, xdot, theta, thetadot], "t_final": s,
"dt": s, "record_every": n, "band_deg": deg, "plant": "paper" or "reaction" (default paper),
optionally "control_period": s (sampled control; default continuous) and "motor": the fields of
a twr.hardware.motor.MotorModel (the wheels' motors; default none)}: on the reaction plant the LFB
is the law re-derived for it and the LQR is designed on its linearisation. The LQR gain is solved
here by python-control, independently of the page's own Riccati solver, and the trajectory by
the numpy engine, the readable reference (not the C code that the page runs as WebAssembly).

Output (stdout, JSON): {"lfb": seconds or null, "lqr": seconds or null}: the time of the first
recorded sample after the last one with |theta| >= band (null if not settled by t_final).
"""

from __future__ import annotations

import json
import math
import sys

import numpy as np

from twr.controllers import LFBController, LFBGains, LQRController
from twr.controllers.lfb_reaction import LFBReactionController
from twr.hardware.motor import MotorModel
from twr.params import RobotParams
from twr.sim.simulate import SimStatus, simulate


def settle_time(t: np.ndarray, theta: np.ndarray, band: float) -> float | None:
    outside = np.nonzero(~(np.abs(theta) < band))[0]
    if outside.size == 0:
        return float(t[0])
    last = outside[-1]
    return None if last + 1 >= len(t) else float(t[last + 1])


def main(argv: list[str]) -> int:
    spec = json.loads(argv[1])
    params = RobotParams(**spec["params"])
    plant = spec.get("plant", "paper")
    lfb = LFBReactionController if plant == "reaction" else LFBController
    controllers = {
        "lfb": lfb(params, LFBGains(**spec["lfb"])),
        "lqr": LQRController.lqr(
            params, q=tuple(spec["lqr"]["q"]), r=spec["lqr"]["r"], plant=plant
        ),
    }
    band = math.radians(spec.get("band_deg", 1.0))
    motor = MotorModel(**spec["motor"]) if spec.get("motor") else None
    out = {}
    for name, ctrl in controllers.items():
        traj = simulate(
            params=params,
            controller=ctrl,
            initial_state=spec["x0"],
            t_final=spec["t_final"],
            dt=spec.get("dt", 1e-3),
            record_every=spec.get("record_every", 10),
            engine="numpy",
            plant=plant,
            control_period=spec.get("control_period"),
            motor=motor,
        )
        ok = traj.status == SimStatus.COMPLETED
        out[name] = settle_time(traj.t, traj.theta, band) if ok else None
    json.dump(out, sys.stdout)
    sys.stdout.write("\n")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
