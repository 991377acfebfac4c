"""The reaction plant's part of the page's vectors (key ``reaction`` of web/test/vectors/web.json),
from the Python library: the linearisation, the design of the re-derived LFB law
(:func:`twr.controllers.lfb_reaction.design_lfb_reaction`) with its singularity, certified tilt,
levels and poles, V0/V1 and the Omega_1 monitor at sampled states, V0/V1 on (theta, thetadot)
grids, LQR gains designed on the reaction plant's linearisation, and short closed-loop
trajectories on the reaction plant (numpy engine). Imported by gen_web_vectors.py.
"""

from __future__ import annotations

import math

import numpy as np
from vector_io import floats, random_states

from twr.controllers import LQRController
from twr.controllers import lfb_reaction as lr
from twr.controllers.lfb import DEFAULT_SINGULAR_GUARD, LFBGains
from twr.design import DEFAULT_REACTION_THETA_TILDE_DEG
from twr.params import RobotParams
from twr.plants.model import linearise
from twr.sim.simulate import simulate

#: Singularity angles of the designs, degrees: those inside the robot's range (tilt_range) are used.
THETA_TILDES_DEG = (10.0, 30.0, 60.0, 80.0, 85.0, 89.0, 93.0, 95.0, 100.0, 120.0, 150.0)
#: k1 values of designs by k1: large ones put the singularity below 90 degrees.
K1S = (0.8, 1.05, 1.2, 1.5, 4.0, 20.0)


def _gains(g: LFBGains) -> dict:
    return {"k1": g.k1, "kd": g.kd, "kv": g.kv, "kw": g.kw}


def _design(p: RobotParams, g: LFBGains, **given) -> dict:
    poles = np.sort_complex(np.roots(lr.characteristic_polynomial(p, g)) / p.time_scale)
    return {
        **given,
        **_gains(g),
        "theta_tilde_rad": lr.theta_tilde(g.k1, p),
        "certified_tilt_rad": lr.certified_tilt(g.k1, p),
        "omega0_level": lr.omega0_level(g.k1, p),
        "omega1_level": lr.omega1_level(g, p),
        "slowest_rate_bound": lr.slowest_rate_bound(p, g.k1),
        "poles_re": floats(poles.real),
        "poles_im": floats(poles.imag),
    }


def design_entries(p: RobotParams) -> dict:
    low, high = (math.degrees(x) for x in lr.tilt_range(p))
    by_tilt = []
    for tt in THETA_TILDES_DEG:
        if tt <= low:
            continue
        for kv in (1.0, 2.5):
            g = lr.design_lfb_reaction(p, math.radians(tt), kv=kv)
            by_tilt.append(_design(p, g, theta_tilde_deg=tt))
    by_k1 = [_design(p, lr.design_lfb_reaction(p, k1=k1)) for k1 in K1S]
    # angles the design refuses (P(0) within the guard, or past the upper end), with the
    # library's message
    refused = []
    for tt in (low - 1.0 if low > 1.0 else 0.5 * low, high, high + 5.0):
        try:
            lr.k1_for_theta_tilde(math.radians(tt), p)
        except ValueError as exc:
            refused.append({"theta_tilde_deg": tt, "message": str(exc)})
    return {
        "theta_tilde_low_deg": low,
        "by_theta_tilde": by_tilt,
        "by_k1": by_k1,
        "refused": refused,
    }


def law_entries(p: RobotParams, rng: np.random.Generator) -> list:
    low = math.degrees(lr.tilt_range(p)[0])
    tilts = [max(DEFAULT_REACTION_THETA_TILDE_DEG, low + 3.0), 120.0]
    gains = [lr.design_lfb_reaction(p, math.radians(t)) for t in tilts]
    gains.append(LFBGains(k1=1.1, kd=0.7, kv=1.3, kw=0.2))  # singular below 90 degrees (paper)
    states, refs = random_states(p, rng, 40, 1.5)
    out = []
    for g in gains:
        ctrl = lr.LFBReactionController(p, g)
        qp = states[:, 1] / p.speed_scale
        thp = states[:, 3] * p.time_scale
        th = states[:, 2]
        out.append(
            {
                "gains": _gains(g),
                "states": [floats(x) for x in states],
                "speed_ref": floats(refs),
                "P": floats(lr.kinetic_coefficient(th, g.k1, p)),
                "mu": floats(lr.mu(th, g.k1, p)),
                "V0": floats(lr.V0(th, thp, g.k1, p)),
                "V1": floats(lr.V1(qp, th, thp, g, p, refs / p.speed_scale)),
                "in_region": [bool(ctrl.in_region(states[i], refs[i])) for i in range(len(states))],
                "torque": [float(ctrl(states[i], refs[i]).torque) for i in range(len(states))],
            }
        )
    return out


def region_grid(p: RobotParams, g: LFBGains) -> dict:
    """V0 and V1 of the reaction law on a (theta, thetadot) grid around its region."""
    tilt = lr.certified_tilt(g.k1, p)
    level0 = lr.omega0_level(g.k1, p)
    rate_max = math.sqrt(2 * level0 / float(lr.kinetic_coefficient(0.0, g.k1, p))) / p.time_scale
    theta = np.linspace(-1.05 * tilt, 1.05 * tilt, 23)
    rate = np.linspace(-1.3 * rate_max, 1.3 * rate_max, 21)
    th, rt = (a.ravel() for a in np.meshgrid(theta, rate))
    thp = rt * p.time_scale
    return {
        "gains": _gains(g),
        "certified_tilt_rad": tilt,
        "omega0_level": level0,
        "omega1_level": lr.omega1_level(g, p),
        "theta": floats(th),
        "thetadot": floats(rt),
        "V0": floats(lr.V0(th, thp, g.k1, p)),
        "slices": [
            {"speed_error": e, "V1": floats(lr.V1(e, th, thp, g, p, 0.0))} for e in (0.0, 0.3, -0.8)
        ],
    }


def lqr_entries(p: RobotParams, weights) -> list:
    out = []
    for q, r in weights:
        ctrl = LQRController.lqr(p, q=q, r=r, plant="reaction")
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


def trajectory_entries(p: RobotParams) -> list:
    """Short closed loops on the reaction plant: the re-derived law and an LQR designed on it."""
    lfb = lr.LFBReactionController(
        p, lr.design_lfb_reaction(p, math.radians(DEFAULT_REACTION_THETA_TILDE_DEG))
    )
    near = lr.LFBReactionController(p, lr.design_lfb_reaction(p, k1=1.1))
    lqr = LQRController.lqr(p, q=(1.0, 100.0, 1.0), r=1e-2, plant="reaction")
    cases = [
        ("reaction lfb continuous from 30 deg", "lfb", lfb, [0, 0, math.radians(30), 0], {}),
        ("reaction lfb continuous from 85 deg", "lfb", lfb, [0, 0, math.radians(85), 0], {}),
        (
            "reaction lfb 100 Hz, torque limit 150 N m, speed ref 0.5",
            "lfb",
            lfb,
            [0, 0.2, math.radians(40), -0.3],
            {"control_period": 1e-2, "torque_limit": 150.0, "speed_ref": 0.5},
        ),
        (
            "reaction lfb falls from 85 deg at 15 rad/s",
            "lfb",
            lfb,
            [0, 0, math.radians(85), 15.0],
            {},
        ),
        (
            "reaction lfb k1 1.1 reaches its singularity",
            "lfb",
            near,
            [0, 0, math.radians(75), 10.0],
            {},
        ),
        ("reaction lqr continuous from 30 deg", "lqr", lqr, [0, 0, math.radians(30), 0], {}),
        (
            "reaction lqr 200 Hz, torque limit 60 N m, speed ref -0.7",
            "lqr",
            lqr,
            [0.1, 0, math.radians(-25), 0.5],
            {"control_period": 5e-3, "torque_limit": 60.0, "speed_ref": -0.7},
        ),
    ]
    out = []
    for name, kind, ctrl, x0, kw in cases:
        tr = simulate(
            params=p,
            controller=ctrl,
            initial_state=x0,
            t_final=1.5,
            dt=1e-3,
            record_every=10,
            engine="numpy",
            plant="reaction",
            **kw,
        )
        out.append(
            {
                "name": name,
                "controller": kind,
                "gains": _gains(ctrl.gains) if kind == "lfb" else None,
                "singular_guard": ctrl.singular_guard if kind == "lfb" else None,
                "K": floats(ctrl.K) if kind == "lqr" else None,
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
                "state": [floats(s) if np.all(np.isfinite(s)) else None for s in tr.state],
                "torque": [float(v) if math.isfinite(v) else None for v in tr.torque],
            }
        )
    return out


def generate(robots: dict[str, RobotParams], lqr_weights, rng: np.random.Generator) -> dict:
    """The ``reaction`` key of web.json for the named robots (the first one's trajectories)."""
    out = {
        "default_theta_tilde_deg": DEFAULT_REACTION_THETA_TILDE_DEG,
        "singular_guard": DEFAULT_SINGULAR_GUARD,
        "robots": {},
    }
    for i, (name, p) in enumerate(robots.items()):
        A, B = linearise(p, "reaction")
        design = design_entries(p)
        grid_tilt = max(DEFAULT_REACTION_THETA_TILDE_DEG, design["theta_tilde_low_deg"] + 3.0)
        out["robots"][name] = {
            "params": p.to_dict(),
            "rho": p.r / p.l,
            "A": [floats(row) for row in A],
            "B": floats(B),
            "design": design,
            "laws": law_entries(p, rng),
            "region_grids": [
                region_grid(p, lr.design_lfb_reaction(p, math.radians(grid_tilt))),
                region_grid(p, lr.design_lfb_reaction(p, k1=1.1)),
            ],
            "lqr": lqr_entries(p, lqr_weights),
            "trajectories": trajectory_entries(p) if i == 0 else [],
        }
    return out
