"""H: the hobby robot (``--preset hobby``, docs/hardware.md) through its motors and sensors.

The motor view of the torque limit: for LFB designs at a few certified tilts and the robot's
default LQR, the largest start from rest each brings upright with ideal torque and through
the two gear motors at each supply voltage, and the worst winding current it takes
(:mod:`twr.analysis.motor_limits`). Then the estimators: the Kalman filter and the complementary
filter on the scenario's IMU and encoders, through the motors, from a few starts: the largest
|pitch| over the last part of each run and which starts recover. Each supply voltage is one
batch of every law and start (:func:`twr.sim.batching.simulate_groups`), each estimator one batch
of its starts.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from twr.analysis.motor_limits import recovery, tilt_grid
from twr.controllers import LQRController
from twr.design import lfb_gains, lfb_law, lqr_default_weights
from twr.experiments import ExperimentResult, register
from twr.experiments.common import rest_state, robot
from twr.figures.plotting import subplots
from twr.hardware.estimators import ComplementaryFilter, KalmanFilter
from twr.hardware.instruments import instruments_from_table
from twr.hardware.motor import motor_from_table
from twr.plants import plant_of_table
from twr.sim.batching import Group, simulate_groups
from twr.sim.simulate import SimStatus

#: The estimators compared, by key: the Kalman filter on the run's plant, the complementary
#: filter that takes the body's acceleration out of the accelerometer, and the one that does
#: not (blind to a lean held by accelerating on the paper's plant, docs/hardware.md).
ESTIMATORS = ("kalman", "complementary", "complementary_uncompensated")


def _lfb(params, theta_tilde_deg: float, plant: str):
    """The designed LFB law of ``plant`` certifying ``theta_tilde_deg``."""
    gains = lfb_gains(params, "designed", math.radians(theta_tilde_deg), plant)
    ctrl = lfb_law(plant).build(params, gains)
    ctrl.name = f"LFB {theta_tilde_deg:g}°"
    return ctrl


def _laws(params, scenario: dict, plant: str) -> dict:
    """``lfb_<tilt>`` for each design and ``lqr``: the robot's default LQR on ``plant``."""
    laws = {f"lfb_{t:g}": _lfb(params, t, plant) for t in scenario["lfb"]["theta_tilde_deg"]}
    q, r = lqr_default_weights(params)
    laws["lqr"] = LQRController.lqr(params, q=q, r=r, plant=plant)
    laws["lqr"].name = "LQR (default weights)"
    return laws


def _motor_view(params, laws, motor, scenario, plant) -> tuple[dict, dict]:
    mv, rn = scenario["motor_view"], scenario["run"]
    tilts = tilt_grid(mv["pitch_step_deg"], mv["pitch_max_deg"])
    starts = np.array([rest_state(t) for t in tilts])
    sim = dict(
        t_final=rn["t_final_s"], dt=rn["dt_s"], control_period=rn["control_period_s"],
        record_every=rn["record_every"], plant=plant,
    )  # fmt: skip
    supplies = [None, *mv["supply_voltages_V"]]  # None: ideal torque
    table = {key: {"largest_tilt_deg": [], "worst_current_A": []} for key in laws}
    for volts in supplies:
        drive = None if volts is None else motor.replace(supply_voltage=volts)
        groups = [Group(ctrl, starts) for ctrl in laws.values()]
        for key, traj in zip(
            laws, simulate_groups(params, groups, motor=drive, **sim), strict=True
        ):
            res = recovery(traj, tilts, drive, rn["upright_deg"])
            if volts is None:
                table[key]["ideal_largest_tilt_deg"] = res.tilt_deg
                table[key]["ideal_worst_torque_Nm"] = res.worst_torque_Nm
            else:
                table[key]["largest_tilt_deg"].append(res.tilt_deg)
                table[key]["worst_current_A"].append(res.worst_current_A)
    arrays = {
        f"{key}_{name}": np.array(row[name])
        for key, row in table.items()
        for name in ("largest_tilt_deg", "worst_current_A")
    }
    return table, arrays


def _estimators(params, ctrl, motor, instruments, scenario, plant) -> tuple[dict, dict]:
    es, rn = scenario["estimators"], scenario["run"]
    starts = np.array([rest_state(p) for p in es["pitch0_deg"]])
    filters = {
        "kalman": KalmanFilter(),  # its model is the simulated plant's
        "complementary": ComplementaryFilter(),
        "complementary_uncompensated": ComplementaryFilter(compensate=False),
    }
    out, arrays = {}, {}
    for key in ESTIMATORS:
        traj = simulate_groups(
            params, [Group(ctrl, starts)], t_final=rn["t_final_s"], dt=rn["dt_s"],
            control_period=rn["control_period_s"], record_every=rn["record_every"], plant=plant,
            motor=motor, instruments=instruments, estimator=filters[key],
        )[0]  # fmt: skip
        tail = traj.t >= traj.t[-1] - es["tail_s"]
        pitch = np.abs(traj.state[:, tail, 2])  # a run that fell ends in NaN: inf, not kept
        worst = np.degrees(np.max(np.where(np.isfinite(pitch), pitch, np.inf), axis=1))
        done = traj.status == SimStatus.COMPLETED
        out[key] = {
            "recovered": [
                bool(ok and w < rn["upright_deg"]) for ok, w in zip(done, worst, strict=True)
            ],
            "tail_max_pitch_deg": [
                float(w) if ok else math.nan for ok, w in zip(done, worst, strict=True)
            ],
            "status": [SimStatus(code).name.lower() for code in traj.status],
        }
        arrays[f"est_{key}_t"] = traj.t
        arrays[f"est_{key}_pitch_deg"] = np.degrees(traj.state[..., 2])
    return out, arrays


def run(scenario: dict, quick: bool) -> ExperimentResult:
    params = robot(scenario, plants=("paper", "reaction"))
    plant = plant_of_table(scenario["robot"], "scenario [robot]", "paper")
    motor = motor_from_table(scenario["motor"], "scenario [motor]")
    instruments = instruments_from_table(scenario["sensors"], "scenario")
    instruments = replace(instruments, seed=scenario["estimators"]["seed"])
    laws = _laws(params, scenario, plant)
    table, arrays = _motor_view(params, laws, motor, scenario, plant)
    est_ctrl = _lfb(params, scenario["lfb"]["estimator_theta_tilde_deg"], plant)
    est, est_arrays = _estimators(params, est_ctrl, motor, instruments, scenario, plant)
    arrays.update(est_arrays)
    volts = scenario["motor_view"]["supply_voltages_V"]
    metrics = {
        "plant": plant,
        "supply_voltages_V": list(volts),
        "current_limit_A": motor.current_limit,
        "stall_current_A": [min(v / motor.resistance, motor.current_limit) for v in volts],
        "no_load_rim_speed_m_s": [
            motor.replace(supply_voltage=v).no_load_speed * params.r for v in volts
        ],
        "names": {key: ctrl.name for key, ctrl in laws.items()},
        "gains": {key: ctrl.describe() for key, ctrl in laws.items()},
        "motor_view": table,
        "pitch_step_deg": scenario["motor_view"]["pitch_step_deg"],
        "estimators": {"pitch0_deg": list(scenario["estimators"]["pitch0_deg"]), **est},
        "estimator_law": est_ctrl.name,
        "upright_deg": scenario["run"]["upright_deg"],
        "tail_s": scenario["estimators"]["tail_s"],
    }
    return ExperimentResult("H", metrics, arrays)


def plot(result: ExperimentResult):
    """The largest recoverable start against the supply voltage (with the worst current),
    and the estimators' runs."""
    m, a = result.metrics, result.arrays
    volts = m["supply_voltages_V"]
    fig, (ax, axc) = subplots(1, 2, figsize=(12.5, 4.6))
    for key, name in m["names"].items():
        (line,) = ax.plot(volts, a[f"{key}_largest_tilt_deg"], "o-", label=name)
        ax.axhline(m["motor_view"][key]["ideal_largest_tilt_deg"], color=line.get_color(), ls=":")
        axc.plot(volts, a[f"{key}_worst_current_A"], "o-", color=line.get_color(), label=name)
    axc.plot(volts, m["stall_current_A"], "k--", lw=0.8, label="stall current min(V/R, limit)")
    ax.set_xlabel("supply voltage (V)")
    ax.set_ylabel("largest start from rest brought upright (deg)")
    ax.set_title(f"H: through the motors (dotted: ideal torque), {m['plant']} plant")
    axc.set_xlabel("supply voltage (V)")
    axc.set_ylabel("worst winding current of one motor (A)")
    axc.set_title("current over the recovering starts")
    for axis in (ax, axc):
        axis.grid(True, alpha=0.3)
        axis.legend(fontsize="small")
    fig2, axes = subplots(1, len(ESTIMATORS), figsize=(15.0, 4.2), squeeze=False)
    for axis, key in zip(axes[0], ESTIMATORS, strict=True):
        for p0, pitch in zip(m["estimators"]["pitch0_deg"], a[f"est_{key}_pitch_deg"], strict=True):
            axis.plot(a[f"est_{key}_t"], pitch, label=f"from {p0:g}°")
        axis.set_title(f"{key.replace('_', ' ')}, {m['estimator_law']}", fontsize="medium")
        axis.set_xlabel("time (s)")
        axis.set_ylabel("true pitch (deg)")
        axis.set_ylim(-30, 30)
        axis.grid(True, alpha=0.3)
        axis.legend(fontsize="small")
    return [("h_motor_view.png", fig, caption(m)), ("h_estimators.png", fig2, estimator_caption(m))]


def _tilt(t: float) -> str:
    return f"{t:g}°" if t > 0 else "none"


def caption(m: dict) -> str:
    """The motor view's caption, every number from the metrics ``m``."""
    v = m["supply_voltages_V"]
    parts = []
    for key, name in m["names"].items():
        row = m["motor_view"][key]
        at = ", ".join(
            f"{_tilt(t)} at {x:g} V" for t, x in zip(row["largest_tilt_deg"], v, strict=True)
        )
        cur = max((c for c in row["worst_current_A"] if math.isfinite(c)), default=math.nan)
        cur_text = f"{cur:.2f} A" if math.isfinite(cur) else "none recovers"
        parts.append(
            f"{name}: {_tilt(row['ideal_largest_tilt_deg'])} with ideal torque, {at}; "
            f"worst current {cur_text}"
        )
    return (
        f"H, the hobby robot on the {m['plant']} plant, starts from rest on a "
        f"{m['pitch_step_deg']:g}° grid: "
        + "; ".join(parts)
        + f" (limit {m['current_limit_A']:g} A)."
    )


def estimator_caption(m: dict) -> str:
    """The estimators' caption from the metrics ``m``."""
    e = m["estimators"]
    parts = []
    for key in ESTIMATORS:
        held = [p for p, ok in zip(e["pitch0_deg"], e[key]["recovered"], strict=True) if ok]
        tails = [
            t for t, ok in zip(e[key]["tail_max_pitch_deg"], e[key]["recovered"], strict=True) if ok
        ]
        tail = f", largest |pitch| at the end {max(tails):.3f}°" if tails else ""
        fell = [
            p for p, s in zip(e["pitch0_deg"], e[key]["status"], strict=True) if s != "completed"
        ]
        lost = f", lost from {', '.join(f'{p:g}°' for p in fell)}" if fell else ", none lost"
        parts.append(
            f"{key}: upright from {', '.join(f'{p:g}°' for p in held) or 'no start'}{tail}{lost}"
        )
    return (
        f"H, {m['estimator_law']} through the motors on the scenario's IMU and encoders: "
        + "; ".join(parts)
        + f" (upright: within {m['upright_deg']:g}° over the last {m['tail_s']:g} s)."
    )


register("H", "The hobby robot through its motors and sensors", "beyond the paper", plot)(run)
