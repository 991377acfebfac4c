"""DC gear motors and their driver: how a torque request becomes the torque the wheels get.

Each wheel has one brushed DC motor behind a gearbox, driven by an H-bridge from the battery.
The motor turns the wheel relative to the body, so its shaft speed is ``N (xdot / r -
thetadot)`` (gear ratio ``N``, wheel radius ``r``; the wheel angle is ``x / r`` and the body's
pitch ``theta``, both positive in the forward sense). Per motor, with winding current ``i``::

    V = R i + L di/dt + Ke N w          (w = xdot / r - thetadot, rad/s at the wheel)
    T_wheel = eta N Kt i                 (N m at the wheel)

and the robot's total torque is twice that (two identical motors). The driver turns a torque
request into a voltage: the current the request needs times ``R`` plus the back-EMF at the
speed it measures (the wheel encoders give it), clipped to the supply (the duty is ``V /
supply_voltage``); the winding current is clipped to ``current_limit`` by the driver's
current limit. So the torque saturates from the voltage (it falls with speed, to zero at the
no-load speed) and from the current, not at a fixed torque. The rotor's inertia, reflected
through the gear (``N^2 J`` per motor), is part of the robot's wheel inertia ``I`` (as
:class:`~twr.params.RobotParams` defines it); :meth:`MotorModel.with_rotors` adds it to a
wheels-only ``I`` and a loop checks that ``I`` is at least that large. The gear efficiency
scales the torque in both directions (a simplification: a real gearbox loses more when
back-driven).

A robot TOML file describes its motors in a ``[motor]`` table (:func:`motor_from_table`,
:func:`load_motor`), validated like :class:`~twr.params.RobotParams`.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path

import numpy as np

from twr.params import (
    RobotParams,
    _spec,
    check_fields,
    finite_real,
    from_table,
    read_toml,
    whole_number,
)

__all__ = [
    "MotorModel",
    "MotorDrive",
    "MOTOR_PRESETS",
    "PRESET_MOTORS",
    "from_datasheet",
    "motor_from_table",
    "load_motor",
]

#: Motors per robot (one per wheel); the torques of the controllers are totals of both.
N_MOTORS = 2


def _optional(unit: str, doc: str, high: float):
    """A field that may be 0 (absent, the default), range [0, high]."""
    meta = {"unit": unit, "doc": doc, "low": 0.0, "high": high, "closed": True}
    return field(default=0.0, metadata=meta)


@dataclass(frozen=True)
class MotorModel:
    """One of the two identical DC gear motors and its driver (SI units, motor side unless
    said otherwise).

    Parameters
    ----------
    torque_constant : float
        Kt, N m/A at the motor shaft.
    back_emf_constant : float
        Ke, V s/rad at the motor shaft (equal to Kt in SI for an ideal motor).
    resistance : float
        Winding resistance R, ohm.
    gear_ratio : float
        N, motor revolutions per wheel revolution.
    gear_efficiency : float
        eta in (0, 1], the fraction of the motor torque that reaches the wheel.
    current_limit : float
        Largest winding current the driver lets through, A.
    supply_voltage : float
        Battery voltage at the driver, V (the largest voltage it can apply, either sign).
    inductance : float
        Winding inductance L, H; 0 (default) treats the current as instantaneous.
    rotor_inertia : float
        Rotor inertia J at the motor shaft, kg m^2; 0 (default) neglects it.
    """

    torque_constant: float = _spec("N m/A", "motor torque constant", 0.0, 100.0)
    back_emf_constant: float = _spec("V s/rad", "motor back-EMF constant", 0.0, 100.0)
    resistance: float = _spec("ohm", "winding resistance", 0.0, 1.0e4)
    gear_ratio: float = _spec("1", "gear ratio (motor turns per wheel turn)", 0.0, 1.0e5)
    gear_efficiency: float = _spec("1", "gear efficiency", 0.0, 1.0)
    current_limit: float = _spec("A", "driver current limit", 0.0, 1.0e4)
    supply_voltage: float = _spec("V", "supply voltage", 0.0, 1.0e4)
    inductance: float = _optional("H", "winding inductance", 10.0)
    rotor_inertia: float = _optional("kg m^2", "rotor inertia at the motor shaft", 1.0)

    def __post_init__(self) -> None:
        check_fields(self)

    @staticmethod
    def field_specs() -> dict[str, dict]:
        """Unit, description and allowed range of each field."""
        return {f.name: dict(f.metadata) for f in fields(MotorModel)}

    def to_dict(self) -> dict[str, float]:
        """The fields, SI units, keyed by name."""
        return asdict(self)

    def replace(self, **changes: float) -> MotorModel:
        """A copy with some fields changed (validated again)."""
        return MotorModel(**{**self.to_dict(), **changes})

    # Hand formulas (per robot: both motors together, at the wheel).
    @property
    def wheel_torque_per_amp(self) -> float:
        """Total wheel torque per ampere of winding current, 2 eta N Kt, N m/A."""
        return N_MOTORS * self.gear_efficiency * self.gear_ratio * self.torque_constant

    @property
    def back_emf_per_wheel_speed(self) -> float:
        """Back-EMF per rad/s of relative wheel speed, Ke N, V s/rad."""
        return self.back_emf_constant * self.gear_ratio

    @property
    def stall_torque(self) -> float:
        """Total wheel torque at zero speed and full voltage, N m (the smaller of the voltage
        stall V/R and the current limit)."""
        current = min(self.supply_voltage / self.resistance, self.current_limit)
        return self.wheel_torque_per_amp * current

    @property
    def no_load_speed(self) -> float:
        """Relative wheel speed at full voltage and zero current, V / (Ke N), rad/s."""
        return self.supply_voltage / self.back_emf_per_wheel_speed

    @property
    def reflected_inertia(self) -> float:
        """Rotor inertia of both motors seen at the wheels, 2 N^2 J, kg m^2."""
        return N_MOTORS * self.gear_ratio**2 * self.rotor_inertia

    def with_rotors(self, params: RobotParams) -> RobotParams:
        """The robot with the motors' reflected rotor inertia added to its wheel inertia ``I``
        (for a robot whose ``I`` counts the wheels alone; a robot's ``I`` includes it)."""
        return params.replace(I=params.I + self.reflected_inertia)

    def check_robot(self, params: RobotParams) -> None:
        """Raise ``ValueError`` when the robot's wheel inertia ``I`` is smaller than the
        motors' reflected rotor inertia it must include."""
        if params.I < self.reflected_inertia:
            raise ValueError(
                f"the robot's I ({params.I:g} kg m^2) must include the motors' reflected rotor "
                f"inertia 2 N^2 J = {self.reflected_inertia:g} kg m^2 (MotorModel.with_rotors)"
            )

    def voltage(self, torque, speed):
        """(driver voltage V, whether it hit the supply) for a total torque request (N m) at
        the relative wheel speed ``speed`` (rad/s): V = R T / (2 eta N Kt) + Ke N speed."""
        current = np.asarray(torque, dtype=float) / self.wheel_torque_per_amp
        emf = self.back_emf_per_wheel_speed * np.asarray(speed, dtype=float)
        wanted = self.resistance * current + emf
        limit = self.supply_voltage
        return np.clip(wanted, -limit, limit), np.abs(wanted) > limit

    def steady_current(self, voltage, speed):
        """Winding current (A) of each motor at the voltage and relative wheel speed when the
        inductance has settled, (V - Ke N speed) / R, before the current limit."""
        emf = self.back_emf_per_wheel_speed * np.asarray(speed, dtype=float)
        return (np.asarray(voltage, dtype=float) - emf) / self.resistance

    def torque(self, voltage, speed):
        """(total wheel torque N m, whether the current limit is active) without inductance."""
        return self.torque_of_current(self.steady_current(voltage, speed))

    def torque_of_current(self, current):
        """(total wheel torque N m, whether the current limit is active) of a current (A)."""
        limit = self.current_limit
        clipped = np.clip(current, -limit, limit)
        return self.wheel_torque_per_amp * clipped, np.abs(current) > limit

    def current_after(self, current, voltage, speed, dt: float):
        """Winding current after ``dt`` s at a constant voltage and speed: the exact solution
        of L di/dt = V - R i - Ke N w (the settled current when L = 0)."""
        target = self.steady_current(voltage, speed)
        if self.inductance == 0.0:
            return target
        decay = math.exp(-dt * self.resistance / self.inductance)
        return target + (np.asarray(current, dtype=float) - target) * decay


class MotorDrive:
    """The motors of a batch of ``n`` members during a run: the engine asks for the voltage
    of a torque request at a control instant and for the torque at a state.

    Without inductance the torque follows the voltage and the speed at every state (every
    RK4 stage); with inductance the winding current is a state of its own, advanced once per
    integration step ``dt`` by :meth:`MotorModel.current_after` at the step's starting speed
    and held over the step.
    """

    def __init__(self, motor: MotorModel, params: RobotParams, n: int):
        n = whole_number(n, "n", low=1, high=MAX_MEMBERS)
        self.motor = motor
        self.radius = params.r
        self.current = np.zeros(n)

    def wheel_speed(self, state) -> np.ndarray:
        """Relative wheel-body speed xdot / r - thetadot, rad/s, of (n, 4) states."""
        state = np.asarray(state, dtype=float)
        return state[..., 1] / self.radius - state[..., 3]

    def command(self, torque, state):
        """(voltage V, whether the supply limited it) for a total torque request (N m)."""
        return self.motor.voltage(torque, self.wheel_speed(state))

    def torque(self, voltage, state):
        """(total wheel torque N m, whether the current limit is active) at ``state``."""
        if self.motor.inductance == 0.0:
            return self.motor.torque(voltage, self.wheel_speed(state))
        return self.motor.torque_of_current(self.current)

    def advance(self, voltage, state, dt: float) -> None:
        """Advance the winding current over one step of ``dt`` s (inductance only)."""
        if self.motor.inductance > 0.0:
            self.current = self.motor.current_after(
                self.current, voltage, self.wheel_speed(state), dt
            )


#: Most members of a drive's batch (simulate's memory guard stops a batch far earlier).
MAX_MEMBERS = 10**8

#: Units and upper bounds of the figures of :func:`from_datasheet` (a gear motor of a robot,
#: from a few grams to a wheelchair's; MotorModel's own ranges check what they give).
DATASHEET_UNITS = {"voltage": "V", "no_load_rpm": "rpm", "no_load_current": "A",
                   "stall_torque": "N m", "stall_current": "A", "gear_ratio": ""}  # fmt: skip
DATASHEET_MAX = {"voltage": 1e3, "no_load_rpm": 1e5, "no_load_current": 1e3,
                 "stall_torque": 1e4, "stall_current": 1e3, "gear_ratio": 1e4}  # fmt: skip


def from_datasheet(
    *,
    voltage: float,
    no_load_rpm: float,
    no_load_current: float,
    stall_torque: float,
    stall_current: float,
    gear_ratio: float,
    current_limit: float | None = None,
    rotor_inertia: float = 0.0,
    inductance: float = 0.0,
) -> MotorModel:
    """A motor from the figures a gear-motor datasheet gives (or a no-load and a stall test)
    at ``voltage`` (V): the no-load speed at the output shaft (rpm) and current (A), the stall
    torque at the output shaft (N m) and current (A), and the gear ratio.

    R = voltage / stall current; Ke = (voltage - R no-load current) / (N no-load speed);
    Kt = Ke (SI); eta = stall torque / (N Kt stall current), capped at 1. The current limit
    defaults to the stall current and the supply to ``voltage``.
    """
    figures = {"voltage": voltage, "no_load_rpm": no_load_rpm, "no_load_current": no_load_current,
               "stall_torque": stall_torque, "stall_current": stall_current,
               "gear_ratio": gear_ratio}  # fmt: skip
    for name, value in figures.items():
        finite_real(value, name, DATASHEET_UNITS[name], positive=True, high=DATASHEET_MAX[name])
    if not no_load_current < stall_current:
        raise ValueError(
            f"no_load_current must be less than stall_current = {stall_current:g} A; "
            f"got {no_load_current:g}"
        )
    resistance = voltage / stall_current
    motor_speed = gear_ratio * no_load_rpm * 2.0 * math.pi / 60.0
    ke = (voltage - resistance * no_load_current) / motor_speed
    efficiency = min(1.0, stall_torque / (gear_ratio * ke * stall_current))
    try:
        return _datasheet_motor(resistance, ke, efficiency, gear_ratio, voltage, stall_current,
                                current_limit, inductance, rotor_inertia)  # fmt: skip
    except ValueError as exc:
        raise ValueError(
            f"the datasheet figures ({', '.join(figures)}) give a motor whose {exc}"
        ) from None


def _datasheet_motor(resistance, ke, efficiency, gear_ratio, voltage, stall_current,
                     current_limit, inductance, rotor_inertia) -> MotorModel:  # fmt: skip
    return MotorModel(
        torque_constant=ke,
        back_emf_constant=ke,
        resistance=resistance,
        gear_ratio=gear_ratio,
        gear_efficiency=efficiency,
        current_limit=stall_current if current_limit is None else current_limit,
        supply_voltage=voltage,
        inductance=inductance,
        rotor_inertia=rotor_inertia,
    )


#: kgf cm in N m.
KGF_CM = 0.0980665

#: Gear motors with published data (see docs/hardware.md for the sources).
#: ``pololu_37d_30``: the Pololu 37D 30:1 metal gearmotor, 12 V (items 4742/4752), from the
#: performance summary of its datasheet (37D Metal Gearmotors, Rev 1.2): no load 330 rpm at
#: 0.2 A, stall 14 kgf cm at 5.5 A. Its rotor inertia is not published; 2e-6 kg m^2 is an
#: estimate for a 37 mm can motor (a 20 mm, 40 g rotor).
MOTOR_PRESETS: dict[str, MotorModel] = {
    "pololu_37d_30": from_datasheet(
        voltage=12.0,
        no_load_rpm=330.0,
        no_load_current=0.2,
        stall_torque=14.0 * KGF_CM,
        stall_current=5.5,
        gear_ratio=30.0,
        rotor_inertia=2.0e-6,
    ),
}


#: The motors of the robot presets of :data:`twr.params.PRESETS` that have them.
PRESET_MOTORS: dict[str, MotorModel] = {"hobby": MOTOR_PRESETS["pololu_37d_30"]}


def motor_from_table(data: dict, where: str) -> MotorModel:
    """A motor from a TOML ``[motor]`` table: every field of :class:`MotorModel` (inductance
    and rotor_inertia default to 0), or ``base = "<motor preset>"`` plus the keys that differ.
    Missing or unknown keys and values out of range are a one-line ``ValueError``."""
    hint = f"give every parameter, or base = one of {sorted(MOTOR_PRESETS)}"
    defaults = {"inductance": 0.0, "rotor_inertia": 0.0}
    return from_table(MotorModel, data, where, "[motor]", MOTOR_PRESETS, defaults, hint)


def load_motor(path: str | Path) -> MotorModel | None:
    """The ``[motor]`` table of a robot TOML file, or None when the file has none."""
    data = read_toml(path, "robot file")
    if "motor" not in data:
        return None
    return motor_from_table(data["motor"], f"robot file {path}")
