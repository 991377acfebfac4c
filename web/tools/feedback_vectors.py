"""The feedback path's part of the page's vectors (key ``feedback`` of web/test/vectors/web.json),
from the Python library: short sampled runs of the numpy engine with a noisy, delayed state
(:class:`twr.hardware.sensing.SensorModel`) or with the MPU-6050-class instruments read through the
complementary or the Kalman filter (:mod:`twr.hardware.instruments`,
:mod:`twr.hardware.estimators`), on both plants, with the LFB law and the LQR, together with the
numbers their generators drew (the noise of ``SensorModel.noise``, the draws of ``InstrumentRun``),
so that the page's loop can be fed the same numbers; the same through the hobby robot's motors
(:mod:`twr.hardware.motor`, the preset and the preset with a winding inductance, with the exact
state, noise or an estimator); and the Kalman gain of :func:`twr.hardware.estimators.kalman_design`
on a few robots, periods and plants (with and without the motor). Imported by gen_web_vectors.py.
"""

from __future__ import annotations

import math
from dataclasses import asdict, replace

import numpy as np
from vector_io import floats, rows

from twr.controllers import LFBController, LQRController
from twr.controllers import lfb_reaction as lr
from twr.design import DEFAULT_REACTION_THETA_TILDE_DEG, design_lfb, lqr_default_weights
from twr.hardware.estimators import MIN_VARIANCE, ComplementaryFilter, KalmanFilter, kalman_design
from twr.hardware.instruments import INSTRUMENT_PRESETS, Instruments
from twr.hardware.motor import MOTOR_PRESETS, PRESET_MOTORS
from twr.hardware.sensing import SensorModel
from twr.params import PRESETS
from twr.sim.simulate import simulate

#: The page's instruments (twr simulate --sensors mpu6050).
PAGE_INSTRUMENTS = "mpu6050"
#: The page's certified tilt on the paper plant for these runs, degrees.
PAPER_TILT_DEG = 70.0
#: Kalman designs checked: periods (s) on each robot and plant.
KALMAN_PERIODS = (1e-3, 5e-3, 2e-2)
#: The page's motor: the hobby robot's (twr.hardware.motor.PRESET_MOTORS["hobby"]).
HOBBY_MOTOR = PRESET_MOTORS["hobby"]
#: The same with a winding inductance (the datasheet gives none): L / R = 0.5 ms, half a step.
INDUCTIVE_MOTOR = HOBBY_MOTOR.replace(inductance=0.5e-3 * HOBBY_MOTOR.resistance)
#: The hobby motor on a 2S battery: the supply limits the voltage from a larger start.
LOW_SUPPLY_MOTOR = HOBBY_MOTOR.replace(supply_voltage=7.4)


def page_settings() -> dict:
    """What the page takes from the library: the instrument set and the estimators' default
    settings (those of ``twr simulate --sensors mpu6050 --estimator E``)."""
    return {
        "instruments": asdict(INSTRUMENT_PRESETS[PAGE_INSTRUMENTS]),
        "complementary": asdict(ComplementaryFilter()),
        "kalman": asdict(KalmanFilter()),
        "kalman_min_variance": MIN_VARIANCE,
        # the page's motors (twr.hardware.motor.MOTOR_PRESETS)
        "motors": {name: m.to_dict() for name, m in MOTOR_PRESETS.items()},
    }


def _controller(robot: str, plant: str, kind: str):
    """The law of a run and its entry (the page configures the same law from it)."""
    p = PRESETS[robot]
    if kind == "lqr":
        q, r = lqr_default_weights(p)  # the page's default weights
        ctrl = LQRController.lqr(p, q=q, r=r, plant=plant)
        return ctrl, {"kind": "lqr", "K": floats(ctrl.K)}
    if plant == "reaction":
        g = lr.design_lfb_reaction(p, math.radians(DEFAULT_REACTION_THETA_TILDE_DEG))
        ctrl, name = lr.LFBReactionController(p, g), "lfb_reaction"
    else:
        ctrl, name = LFBController(p, design_lfb(p, math.radians(PAPER_TILT_DEG))), "lfb"
    g = ctrl.gains
    gains = {"k1": g.k1, "kd": g.kd, "kv": g.kv, "kw": g.kw}
    return ctrl, {"kind": name, "gains": gains, "guard": ctrl.singular_guard}


def _draws(instruments: Instruments, n_samples: int):
    """The draws of member 0 of an InstrumentRun, in its order (the bias spread, then four a
    sample), checked against the run's own arrays."""
    rng = np.random.default_rng((int(instruments.seed), 0))
    spread = rng.standard_normal()
    draws = rng.standard_normal((n_samples, 4))
    run = instruments.start(1, n_samples, 1.0, 1.0, 9.81)
    assert np.array_equal(run.gyro_noise[0], instruments.gyro.noise_std * draws[:, 0])
    assert np.array_equal(run.accel_noise[0], instruments.accelerometer.noise_std * draws[:, 2:])
    return float(spread), rows(draws)


#: The noise of the noisy run through the motors.
MOTOR_NOISE_STD = (0.0, 0.01, math.radians(0.2), math.radians(1.0))


def _motor_case(what, plant, law, mode, delay, start, period, motor, extra=None):
    """A run of the hobby robot through ``motor`` (an entry of :data:`RUN_CASES`)."""
    fb = {"mode": mode, "delay": delay}
    if mode == "noisy":
        fb["noise_std"] = MOTOR_NOISE_STD
    name = f"motor {what}" if what.startswith(("at ", "with ")) else f"motor: {what}"
    settings = {"control_period": period, "motor": motor, **(extra or {})}
    return (f"{name}, hobby robot, {plant} plant", "hobby", plant, law, fb, start, settings)


#: (name, robot, plant, law, feedback, start (deg, deg/s), settings)
RUN_CASES = [
    (
        "noisy LFB 100 Hz, delay 2, paper plant",
        "paper",
        "paper",
        "lfb",
        {
            "mode": "noisy",
            "noise_std": (0.0, 0.02, math.radians(0.5), math.radians(2.0)),
            "delay": 2,
        },
        (20.0, 0.0),
        {"control_period": 1e-2},
    ),
    (
        "noisy LQR 200 Hz, delay 1, reaction plant, limit 150 N m, speed ref 0.3",
        "paper",
        "reaction",
        "lqr",
        {
            "mode": "noisy",
            "noise_std": (0.01, 0.05, math.radians(1.0), math.radians(5.0)),
            "delay": 1,
        },
        (-15.0, 10.0),
        {"control_period": 5e-3, "torque_limit": 150.0, "speed_ref": 0.3},
    ),
    # from the singularity with no pitch noise: the first output is SINGULAR, and it ends the
    # run three periods later, when the delay line applies it
    (
        "noisy LFB 100 Hz, delay 3: the singular output ends the run when applied",
        "paper",
        "paper",
        "lfb",
        {"mode": "noisy", "noise_std": (0.0, 0.05, 0.0, math.radians(5.0)), "delay": 3},
        (PAPER_TILT_DEG, 0.0),
        {"control_period": 1e-2},
    ),
    (
        "noisy LQR 50 Hz, delay 2, limit 40 N m: falls",
        "paper",
        "paper",
        "lqr",
        {
            "mode": "noisy",
            "noise_std": (0.0, 0.02, math.radians(0.5), math.radians(2.0)),
            "delay": 2,
        },
        (45.0, 0.0),
        {"control_period": 2e-2, "torque_limit": 40.0},
    ),
    (
        "complementary LFB 200 Hz, hobby robot, paper plant",
        "hobby",
        "paper",
        "lfb",
        {"mode": "complementary", "delay": 0},
        (10.0, 0.0),
        {"control_period": 5e-3},
    ),
    (
        "complementary LQR 200 Hz, hobby robot, reaction plant",
        "hobby",
        "reaction",
        "lqr",
        {"mode": "complementary", "delay": 0},
        (10.0, 0.0),
        {"control_period": 5e-3},
    ),
    (
        "complementary LFB 100 Hz, delay 1, paper robot, reaction plant",
        "paper",
        "reaction",
        "lfb",
        {"mode": "complementary", "delay": 1},
        (10.0, 0.0),
        {"control_period": 1e-2},
    ),
    (
        "kalman LFB 200 Hz, hobby robot, reaction plant",
        "hobby",
        "reaction",
        "lfb",
        {"mode": "kalman", "delay": 0},
        (10.0, 0.0),
        {"control_period": 5e-3},
    ),
    (
        "kalman LQR 100 Hz, hobby robot, paper plant, speed ref 0.2",
        "hobby",
        "paper",
        "lqr",
        {"mode": "kalman", "delay": 0},
        (10.0, 0.0),
        {"control_period": 1e-2, "speed_ref": 0.2},
    ),
    (
        "kalman LFB 100 Hz, delay 1, paper robot, paper plant",
        "paper",
        "paper",
        "lfb",
        {"mode": "kalman", "delay": 1},
        (20.0, 0.0),
        {"control_period": 1e-2},
    ),
    (
        "kalman LQR 200 Hz, paper robot, reaction plant, limit 100 N m",
        "paper",
        "reaction",
        "lqr",
        {"mode": "kalman", "delay": 0},
        (20.0, 0.0),
        {"control_period": 5e-3, "torque_limit": 100.0},
    ),
    # through the hobby robot's motors: the held command is the driver's voltage
    *(
        _motor_case(*case)
        for case in [
            ("exact LFB 200 Hz", "paper", "lfb", "exact", 0, (10.0, 0.0), 5e-3, HOBBY_MOTOR),
            (
                "exact LQR 100 Hz, speed ref 0.2",
                "reaction",
                "lqr",
                "exact",
                0,
                (-10.0, 20.0),
                1e-2,
                HOBBY_MOTOR,
                {"speed_ref": 0.2},
            ),
            (
                "at 7.4 V: exact LFB 200 Hz, delay 1, limit 1.5 N m",
                "paper",
                "lfb",
                "exact",
                1,
                (20.0, 0.0),
                5e-3,
                LOW_SUPPLY_MOTOR,
                {"torque_limit": 1.5},
            ),
            (
                "with inductance: noisy LQR 200 Hz, delay 1",
                "paper",
                "lqr",
                "noisy",
                1,
                (15.0, 0.0),
                5e-3,
                INDUCTIVE_MOTOR,
            ),
            ("kalman LFB 200 Hz", "paper", "lfb", "kalman", 0, (10.0, 0.0), 5e-3, HOBBY_MOTOR),
            (
                "complementary LQR 100 Hz",
                "reaction",
                "lqr",
                "complementary",
                0,
                (10.0, 0.0),
                1e-2,
                HOBBY_MOTOR,
            ),
            (
                "with inductance: kalman LQR 200 Hz",
                "reaction",
                "lqr",
                "kalman",
                0,
                (10.0, 0.0),
                5e-3,
                INDUCTIVE_MOTOR,
            ),
        ]
    ),
]

T_FINAL = 1.5
DT = 1e-3
RECORD_EVERY = 10
SEED = 7


def run_entries() -> list:
    out = []
    for name, robot, plant, law, fb, (pitch, rate), kw in RUN_CASES:
        p = PRESETS[robot]
        ctrl, law_entry = _controller(robot, plant, law)
        x0 = [0.0, 0.0, math.radians(pitch), math.radians(rate)]
        period = kw["control_period"]
        n_samples = int(round(T_FINAL / DT)) // int(round(period / DT)) + 1
        extra, draws = {}, {}
        motor = kw.get("motor")
        if fb["mode"] == "exact":
            if fb["delay"]:
                extra["sensor"] = SensorModel(delay_periods=fb["delay"])
        elif fb["mode"] == "noisy":
            sensor = SensorModel(noise_std=fb["noise_std"], delay_periods=fb["delay"], seed=SEED)
            extra["sensor"] = sensor
            draws["noise"] = rows(sensor.noise(1, n_samples)[0])
        else:
            instruments = replace(INSTRUMENT_PRESETS[PAGE_INSTRUMENTS], seed=SEED)
            estimator = ComplementaryFilter() if fb["mode"] == "complementary" else KalmanFilter()
            extra.update(instruments=instruments, estimator=estimator)
            if fb["delay"]:
                extra["sensor"] = SensorModel(delay_periods=fb["delay"])
            draws["spread"], draws["draws"] = _draws(instruments, n_samples)
        tr = simulate(
            params=p,
            controller=ctrl,
            initial_state=x0,
            t_final=T_FINAL,
            dt=DT,
            record_every=RECORD_EVERY,
            engine="numpy",
            plant=plant,
            **kw,
            **extra,
        )
        out.append(
            {
                "name": name,
                "robot": p.to_dict(),
                "plant": plant,
                "controller": law_entry,
                "feedback": {
                    "mode": fb["mode"],
                    "noise_std": floats(fb.get("noise_std", (0.0,) * 4)),
                    "delay": fb["delay"],
                    **draws,
                },
                "initial_state": floats(x0),
                "dt": DT,
                "record_every": RECORD_EVERY,
                "t_final": T_FINAL,
                "control_period": period,
                "torque_limit": kw.get("torque_limit"),
                "speed_ref": kw.get("speed_ref", 0.0),
                "motor": None if motor is None else motor.to_dict(),
                "status": int(tr.status),
                "end_time": float(tr.end_time),
                "t": floats(tr.t),
                "state": [floats(s) if np.all(np.isfinite(s)) else None for s in tr.state],
                "torque": [float(v) if math.isfinite(v) else None for v in tr.torque],
                "saturated": [bool(v) for v in tr.saturated],
            }
        )
    return out


def kalman_entries(robots: dict) -> list:
    """kalman_design on each robot, period and plant, with the page's instruments and with
    exact ones (the smallest variances), at the default torque noise; on the hobby robot also
    through its motors (the input is then the driver's voltage)."""
    out = []
    sets = {PAGE_INSTRUMENTS: INSTRUMENT_PRESETS[PAGE_INSTRUMENTS], "exact": Instruments()}
    cases = [(robot, p, None) for robot, p in robots.items()] + [
        ("hobby", PRESETS["hobby"], HOBBY_MOTOR)
    ]
    for robot, p, motor in cases:
        for plant in ("paper", "reaction"):
            for period in KALMAN_PERIODS:
                for inst_name, inst in sets.items():
                    std = KalmanFilter().torque_std
                    d = kalman_design(p, period, inst, std, motor=motor, plant=plant)
                    out.append(
                        {
                            "robot": robot,
                            "params": p.to_dict(),
                            "plant": plant,
                            "period": period,
                            "instruments": inst_name,
                            "instrument_settings": asdict(inst),
                            "torque_std": std,
                            "motor": None if motor is None else motor.to_dict(),
                            **{k: rows(d[k]) for k in ("A", "C", "P", "K")},
                            "B": floats(d["B"]),
                            "D": floats(d["D"]),
                        }
                    )
    return out


def generate(robots: dict) -> dict:
    return {"runs": run_entries(), "kalman": kalman_entries(robots), "settings": page_settings()}
