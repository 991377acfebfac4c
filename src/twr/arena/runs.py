"""How the protocol's runs are made: the base loop of a setup, the nominal starts and one
run per grid point of a perturbation kind (:mod:`twr.arena.kinds`), each judged by
:func:`twr.arena.protocol.outcome`.

The C engine runs what it implements (the built-in LFB and LQR laws on a flat floor, with
the noise, delay, instruments and motors, and the model error, one run per perturbed robot);
pushes, slopes, torque noise and every plug-in run on the numpy engine (a plug-in's model
error as one batch of the perturbed robots), and floor friction on
the slip model (DOP853, the law evaluated continuously): each kind's result names its engine.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from twr.arena.disturbed import TorqueNoise
from twr.arena.kinds import KINDS, point_label, points
from twr.arena.plugins import start_run
from twr.arena.protocol import FALL_ANGLE_DEG, Sizes, outcome
from twr.hardware.estimators import KalmanFilter
from twr.hardware.instruments import INSTRUMENT_PRESETS
from twr.hardware.sensing import SensorModel
from twr.plants import Plant
from twr.plants.impulse import Push
from twr.robot import Robot
from twr.sim.batching import RobotBatch
from twr.sim.engines import libtwr
from twr.sim.simulate import simulate
from twr.sim.slip import run_slip

__all__ = ["Setup", "start_state", "run_starts", "run_kind", "kind_applies", "SEED"]

#: Seed of every random draw of the arena (sensor and torque noise).
SEED = 2024
#: Status of the slip model -> outcome.
_SLIP_OUTCOMES = {"fell": "fell", "lifted_off": "lifted_off", "chattering": "chattering"}


@dataclass(frozen=True)
class Setup:
    """The robot (its parameters and its own motors), the plant it moves by, the sizes."""

    robot: Robot
    plant: Plant
    size: Sizes

    @property
    def params(self):
        return self.robot.params

    def loop(self, **changes) -> dict:
        """The keywords of :func:`twr.sim.simulate.simulate` of a protocol run, with changes."""
        size = self.size
        n_steps = int(round(size.horizon_s / size.dt_s))
        loop = dict(
            params=self.params,
            plant=self.plant,
            t_final=size.horizon_s,
            dt=size.dt_s,
            control_period=size.control_period_s,
            fall_angle=math.radians(FALL_ANGLE_DEG),
            record_every=n_steps,  # the start and the last integration step
        )
        return {**loop, **changes}


def start_state(tilt_deg: float) -> np.ndarray:
    """Rest at the tilt (deg)."""
    return np.array([0.0, 0.0, math.radians(tilt_deg), 0.0])


def _outcomes(traj) -> list[str]:
    status = np.atleast_1d(traj.status)
    final = np.asarray(traj.state).reshape(len(status), -1, 4)[:, -1]
    return [outcome(int(s), f) for s, f in zip(status, final, strict=True)]


def run_starts(ctrl, setup: Setup, tilts_deg, torque_limit: float | None = None) -> list[dict]:
    """One batch from rest at each tilt (deg): per start its outcome and the step metrics."""
    x0 = np.array([start_state(t) for t in tilts_deg])
    start_run(ctrl)
    traj = simulate(initial_state=x0, controller=ctrl, **setup.loop(torque_limit=torque_limit))
    metrics = traj.step_metrics
    rows = []
    for i, (tilt, result) in enumerate(zip(tilts_deg, _outcomes(traj), strict=True)):
        rows.append(
            {
                "tilt_deg": float(tilt),
                "outcome": result,
                "engine": traj.meta["engine"],
                **{k: float(np.atleast_1d(v)[i]) for k, v in metrics.items()},
            }
        )
    return rows


def kind_applies(kind: str, setup: Setup, ctrl=None) -> str:
    """Why ``kind`` does not apply to the setup or the law ``ctrl`` ("" when it does)."""
    if kind == "motor" and setup.robot.motor is None:
        return f"the robot ({setup.robot.source}) has no motor"
    if kind == "friction" and getattr(_innermost(ctrl), "control_period", None) is not None:
        # the slip model evaluates the law at every DOP853 stage, which would advance a
        # sampled law's memory (integrators, warm starts) at each of them
        return "the slip model runs a law continuously, and this law keeps a sampled memory"
    return ""


def _innermost(ctrl):
    """The law inside a chain of wrappers (``inner``)."""
    while getattr(ctrl, "inner", None) is not None:
        ctrl = ctrl.inner
    return ctrl


def run_kind(ctrl, setup: Setup, kind: str) -> dict:
    """Every point of ``kind``'s grid: labels, outcomes, the engines, and the score (the
    fraction of successes over the grid)."""
    spec = next(k for k in KINDS if k.name == kind)
    grid = points(kind, setup.size)
    x0 = start_state(0.0 if spec.upright_start else setup.size.start_tilt_deg)
    if kind == "model":
        results, engines = _model_runs(ctrl, setup, grid, x0)
    elif kind == "torque_noise":  # one batch, each member its own noise level
        std = np.array([p["value"] for p in grid]) * setup.params.torque_scale
        noisy = TorqueNoise(ctrl, std, SEED)
        start_run(ctrl)
        traj = simulate(initial_state=np.tile(x0, (len(grid), 1)), controller=noisy, **setup.loop())
        results, engines = _outcomes(traj), [traj.meta["engine"]]
    else:
        results, engines = [], []
        for point in grid:
            result, engine = _point_run(ctrl, setup, kind, point, x0)
            results.append(result)
            engines.append(engine)
    score = sum(r == "success" for r in results) / len(results)
    return {
        "kind": kind,
        "points": grid,
        "labels": [point_label(kind, p) for p in grid],
        "outcomes": results,
        "engines": sorted(set(engines)),
        "start_tilt_deg": math.degrees(x0[2]),
        "score": score,
    }


def _model_runs(ctrl, setup: Setup, grid, x0):
    """The perturbed robots: one C run each where libtwr implements the law, otherwise one
    numpy batch of them all (the numpy engine runs a batch of plants)."""
    params = setup.params
    robots = [
        replace(params, **{p["parameter"]: getattr(params, p["parameter"]) * p["factor"]})
        for p in grid
    ]
    if libtwr.usable(ctrl, setup.plant):
        results = []
        for robot in robots:
            traj = simulate(initial_state=x0, controller=ctrl, **setup.loop(params=robot))
            results.append(_outcomes(traj)[0])
        return results, [traj.meta["engine"]]
    loop = setup.loop(params=RobotBatch.of(robots))
    start_run(ctrl)
    traj = simulate(initial_state=np.tile(x0, (len(robots), 1)), controller=ctrl, **loop)
    return _outcomes(traj), [traj.meta["engine"]]


def _point_run(ctrl, setup: Setup, kind: str, point: dict, x0) -> tuple[str, str]:
    """The outcome and the engine of one grid point's run."""
    params = setup.params
    value = point.get("value")
    changes = {}
    if kind == "sensor_noise":
        mpu = INSTRUMENT_PRESETS["mpu6050"]
        gyro = replace(
            mpu.gyro,
            noise_std=mpu.gyro.noise_std * value,
            bias=mpu.gyro.bias * value,
            bias_walk=mpu.gyro.bias_walk * value,
        )
        accel = replace(mpu.accelerometer, noise_std=mpu.accelerometer.noise_std * value)
        changes = dict(
            instruments=replace(mpu, gyro=gyro, accelerometer=accel, seed=SEED),
            estimator=KalmanFilter(torque_std=0.2 * params.torque_scale),
        )
    elif kind == "delay":
        changes = dict(sensor=SensorModel(delay_periods=int(value)))
    elif kind == "motor":
        motor = setup.robot.motor
        changes = dict(
            motor=motor.replace(
                supply_voltage=point["supply_V"],
                current_limit=motor.current_limit * point["current_fraction"],
            )
        )
    elif kind == "push":
        impulse = value * (params.M + params.m) * math.sqrt(params.g * params.l)
        changes = dict(push=Push(impulse=impulse, time=0.5, height=params.l))
    elif kind == "slope":
        changes = dict(slope=math.radians(value))
    elif kind == "friction":
        start_run(ctrl)
        run = run_slip(
            params,
            ctrl,
            plant=setup.plant,
            mu=value,
            initial_state=x0,
            t_final=setup.size.horizon_s,
            fall_angle=math.radians(FALL_ANGLE_DEG),
            sample_dt=setup.size.horizon_s / 4,
        )
        if run.status != "completed":
            return _SLIP_OUTCOMES[run.status], "slip (DOP853)"
        return outcome(0, run.state[-1, :4]), "slip (DOP853)"
    start_run(ctrl)
    traj = simulate(initial_state=x0, controller=ctrl, **setup.loop(**changes))
    return _outcomes(traj)[0], traj.meta["engine"]
