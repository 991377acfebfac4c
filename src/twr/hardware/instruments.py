"""What a robot's sensors read: a gyro, an accelerometer and wheel encoders.

The instruments sit on the body; at every control instant of a sampled loop they read the
true motion (the state layout of :mod:`twr.plants.model`: x, xdot, theta, thetadot, positive
forward):

- **gyro**: the pitch rate plus a bias plus white noise; the bias starts at ``bias`` (plus a
  spread ``bias_std`` drawn per member) and drifts as a random walk of ``bias_walk``
  rad/s per sqrt(s);
- **accelerometer**: the specific force (acceleration minus gravity) at its mounting point,
  ``height`` above the axle along the body, on the body's forward and up axes::

      f_fwd = xddot cos(theta) + height thetaddot - g sin(theta)
      f_up  = xddot sin(theta) - height thetadot^2 + g cos(theta)

  so the naive tilt ``atan2(-f_fwd, f_up)`` is the pitch only while the robot does not
  accelerate; plus white noise on each axis;
- **encoders**: the wheel's angle relative to the body, ``x / r - theta``, counted in
  ``counts_per_rev`` counts per wheel revolution (floor; 0 counts at x = 0 with the body
  upright); ``counts_per_rev = 0`` reads the angle exactly.

Each member of a batch draws its noise from its own generator seeded by (seed, member
index), all of it at the start of a run, so a member's readings do not depend on the rest of
the batch.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import NamedTuple

import numpy as np

from twr.params import check_fields, finite_real, from_table, read_toml, whole_number

__all__ = [
    "Gyro",
    "Accelerometer",
    "Encoder",
    "Instruments",
    "Readings",
    "InstrumentRun",
    "INSTRUMENT_PRESETS",
    "instruments_from_table",
    "load_instruments",
]


def _zero_ok(unit: str, doc: str, high: float = 1.0e6, low: float = 0.0):
    meta = {"unit": unit, "doc": doc, "low": low, "high": high, "closed": True}
    return field(default=0.0, metadata=meta)


@dataclass(frozen=True)
class Gyro:
    """Pitch-rate gyro: white noise (rad/s per sample), initial bias (rad/s) with a spread
    drawn per member (rad/s), bias random walk (rad/s per sqrt(s))."""

    noise_std: float = _zero_ok("rad/s", "gyro white noise per sample")
    bias: float = _zero_ok("rad/s", "gyro initial bias", 1.0e3, -1.0e3)
    bias_std: float = _zero_ok("rad/s", "spread of the initial bias across members")
    bias_walk: float = _zero_ok("rad/s/sqrt(s)", "gyro bias random walk")

    def __post_init__(self) -> None:
        check_fields(self)


@dataclass(frozen=True)
class Accelerometer:
    """Two-axis accelerometer (body forward and up): white noise per axis (m/s^2 per
    sample) and its mounting height above the axle along the body (m)."""

    noise_std: float = _zero_ok("m/s^2", "accelerometer white noise per sample and axis")
    height: float = _zero_ok("m", "accelerometer height above the axle", 100.0, -100.0)

    def __post_init__(self) -> None:
        check_fields(self)


@dataclass(frozen=True)
class Encoder:
    """Wheel encoder on the motor's axis (wheel relative to body): counts per wheel
    revolution (0: exact)."""

    counts_per_rev: int = 0

    def __post_init__(self) -> None:
        cpr = self.counts_per_rev
        if (
            isinstance(cpr, bool)
            or not isinstance(cpr, numbers.Integral)
            or not (0 <= cpr <= 10**9)
        ):
            raise ValueError(
                f"counts_per_rev (encoder counts per wheel revolution) must be an integer in "
                f"[0, 1e9] (0: exact); got {cpr!r}"
            )

    @property
    def resolution(self) -> float:
        """One count, rad (0 for an exact encoder)."""
        return 0.0 if self.counts_per_rev == 0 else 2.0 * math.pi / self.counts_per_rev


class Readings(NamedTuple):
    """One reading of every member's instruments at a control instant."""

    #: Gyro, rad/s (n,).
    gyro: np.ndarray
    #: Specific force on the body's forward and up axes, m/s^2 (n,) each.
    accel_forward: np.ndarray
    accel_up: np.ndarray
    #: Wheel angle relative to the body as the encoder reads it, rad (n,): counts times the
    #: resolution.
    wheel_angle: np.ndarray


@dataclass(frozen=True)
class Instruments:
    """The gyro, accelerometer and encoders of a robot, and the seed of their noise."""

    gyro: Gyro = Gyro()
    accelerometer: Accelerometer = Accelerometer()
    encoder: Encoder = Encoder()
    seed: int = 0

    def __post_init__(self) -> None:
        for name, kind in (("gyro", Gyro), ("accelerometer", Accelerometer), ("encoder", Encoder)):
            if not isinstance(getattr(self, name), kind):
                raise ValueError(f"{name} must be a twr.hardware.instruments.{kind.__name__}")
        whole_number(self.seed, "seed", high=2**63 - 1)

    def start(self, n: int, n_samples: int, period: float, radius: float, g: float):
        """The instruments of ``n`` members for ``n_samples`` readings every ``period`` s."""
        return InstrumentRun(self, n, n_samples, period, radius, g)

    def draws(self, n: int, n_samples: int, period: float) -> np.ndarray:
        """Every random number of ``n`` members' ``n_samples`` readings every ``period`` s,
        shape (n, n_samples, 4): per sample the gyro's bias (initial bias, its spread and the
        walk so far), the gyro's noise, the accelerometer's forward and up noise. Both
        engines read them from here (the C engine gets this array)."""
        gyro = self.gyro
        # Per member: the initial-bias draw, then per sample gyro noise, bias step, two axes.
        normal = np.zeros((n, n_samples, 4))
        spread = np.zeros(n)
        for i in range(n):
            rng = np.random.default_rng((int(self.seed), i))
            spread[i] = rng.standard_normal()
            normal[i] = rng.standard_normal((n_samples, 4))
        walk = gyro.bias_walk * math.sqrt(period) * normal[:, :, 1]
        # the bias at sample j has taken j steps of the walk
        walk = np.concatenate([np.zeros((n, 1)), np.cumsum(walk[:, :-1], axis=1)], axis=1)
        out = np.empty((n, n_samples, 4))
        out[:, :, 0] = gyro.bias + gyro.bias_std * spread[:, None] + walk
        out[:, :, 1] = gyro.noise_std * normal[:, :, 0]
        out[:, :, 2:] = self.accelerometer.noise_std * normal[:, :, 2:]
        return out


#: Most readings (members x samples) of one run: their draws take 32 bytes each (3.2 GB).
MAX_DRAWS = 10**8


class InstrumentRun:
    """The instruments of a batch during a run: :meth:`read` gives the next reading."""

    def __init__(self, spec: Instruments, n: int, n_samples: int, period: float, radius, g):
        n = whole_number(n, "n", low=1)
        n_samples = whole_number(n_samples, "n_samples", low=1)
        if n * n_samples > MAX_DRAWS:
            raise ValueError(
                f"n x n_samples must be at most {MAX_DRAWS:.0e} readings; got {n} x {n_samples}"
            )
        period = finite_real(period, "period", "s", positive=True)
        radius = finite_real(radius, "radius", "m", positive=True)
        g = finite_real(g, "g", "m/s^2", positive=True)
        self.spec, self.radius, self.g = spec, radius, g
        draws = spec.draws(n, n_samples, period)
        self.bias, self.gyro_noise = draws[:, :, 0], draws[:, :, 1]
        self.accel_noise = draws[:, :, 2:]
        self.sample = 0

    def read(self, state, xddot, thetaddot) -> Readings:
        """The reading of the (n, 4) true states with their accelerations (m/s^2, rad/s^2)."""
        j = self.sample
        self.sample += 1
        theta, thetadot = state[:, 2], state[:, 3]
        h, g = self.spec.accelerometer.height, self.g
        s, c = np.sin(theta), np.cos(theta)
        forward = xddot * c + h * thetaddot - g * s + self.accel_noise[:, j, 0]
        up = xddot * s - h * thetadot**2 + g * c + self.accel_noise[:, j, 1]
        gyro = thetadot + self.bias[:, j] + self.gyro_noise[:, j]
        angle = state[:, 0] / self.radius - theta
        step = self.spec.encoder.resolution
        if step > 0.0:
            angle = np.floor(angle / step) * step
        return Readings(gyro, forward, up, angle)


#: Named instrument sets (docs/hardware.md gives the sources). ``mpu6050``: an MPU-6050-class
#: IMU 0.1 m above the axle (gyro 0.05 deg/s and accelerometer 0.04 m/s^2 per sample, from
#: the datasheet's noise densities at 100 Hz; 1 deg/s of bias left after a start-up
#: calibration, drifting 0.01 deg/s per sqrt(s), an assumption) and the 1920 counts per wheel
#: revolution of the Pololu 37D 30:1 motor's encoder (64 per motor revolution).
INSTRUMENT_PRESETS: dict[str, Instruments] = {
    "mpu6050": Instruments(
        gyro=Gyro(
            noise_std=math.radians(0.05), bias=math.radians(1.0), bias_walk=math.radians(0.01)
        ),
        accelerometer=Accelerometer(noise_std=0.04, height=0.1),
        encoder=Encoder(counts_per_rev=1920),
    ),
}


#: The parts of an instrument set, as the sub-tables of a ``[sensors]`` table name them.
PARTS = {"gyro": Gyro, "accelerometer": Accelerometer, "encoder": Encoder}


def instruments_from_table(data: dict, where: str) -> Instruments:
    """Instruments from a TOML ``[sensors]`` table: optional ``base = "<instrument preset>"``
    (default: exact instruments) and sub-tables ``[sensors.gyro]``,
    ``[sensors.accelerometer]``, ``[sensors.encoder]`` with the fields that differ from it
    (SI units). Unknown keys and values out of range are a one-line ``ValueError``; the seed
    is not part of the table (the run gives it)."""
    if not isinstance(data, dict):
        raise ValueError(f"{where}: [sensors] must be a table; got {data!r}")
    data = dict(data)
    base = data.pop("base", None)
    if base is not None and (not isinstance(base, str) or base not in INSTRUMENT_PRESETS):
        raise ValueError(
            f"{where}: [sensors] base must be one of {sorted(INSTRUMENT_PRESETS)}; got {base!r}"
        )
    unknown = sorted(set(data) - set(PARTS))
    if unknown:
        raise ValueError(f"{where}: [sensors] unknown keys {unknown}; allowed {['base', *PARTS]}")
    start = Instruments() if base is None else INSTRUMENT_PRESETS[base]
    parts = {}
    for name, kind in PARTS.items():
        defaults = asdict(getattr(start, name))
        what = f"[sensors.{name}]"
        parts[name] = from_table(kind, data.get(name, {}), where, what, {}, defaults, "")
    return Instruments(**parts)


def load_instruments(path: str | Path) -> Instruments | None:
    """The ``[sensors]`` table of a robot TOML file, or None when the file has none."""
    data = read_toml(path, "robot file")
    if "sensors" not in data:
        return None
    return instruments_from_table(data["sensors"], f"robot file {path}")
