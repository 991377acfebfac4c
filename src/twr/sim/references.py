"""The speed and yaw-rate references of the turning loop (:mod:`.turning_loop`): a constant
pair, a profile in time, or a path tracker (:mod:`.pursuit`).

A reference has a ``period``: None for a function of time the engines evaluate wherever they
evaluate the law (every RK4 stage, every right-hand side of DOP853), or a sampling period (s)
at which the reference is computed from the state and held (zero-order hold), as an outer
loop on a robot. ``start(n)`` gives the run of ``n`` members, whose ``sample(t, states)`` returns
a :class:`ReferenceSample`; a time reference also has ``at(t)``.

A profile file is a CSV file with the header ``t_s,speed_m_s,yaw_rate_rad_s`` or a TOML file
with a table ``[profile]`` of those three arrays (:mod:`.columns`): times from 0, increasing;
between two rows both references are interpolated linearly, after the last row held. Every
reference is checked against the inner wheel's lift-off (docs/turning.md, section 5): a
steady turn at |v psidot| = (M + m) g d / K has no solution in the model, so a reference
that asks for one is refused (:func:`check_liftoff`).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from twr.hardware.contact_turning import liftoff_turn_rate
from twr.params import RobotParams, finite_real
from twr.sim.columns import read_columns

__all__ = [
    "SPEED_LIMIT",
    "YAW_RATE_LIMIT",
    "ReferenceSample",
    "ConstantReference",
    "ProfileReference",
    "load_profile",
    "check_liftoff",
    "liftoff_product",
]

#: Largest |speed| (m/s) and |yaw rate| (rad/s) of a reference.
SPEED_LIMIT, YAW_RATE_LIMIT = 50.0, 100.0


@dataclass(frozen=True)
class ReferenceSample:
    """The references of each member at one instant: ``speed`` (m/s) and ``yaw_rate`` (rad/s),
    (N,) each, and ``done`` (N,) bool, the members whose reference has nothing more to ask
    (a path tracker at the end of its path)."""

    speed: np.ndarray
    yaw_rate: np.ndarray
    done: np.ndarray


def liftoff_product(params: RobotParams) -> float:
    """The |v psidot| (m/s^2) of a steady turn at which the inner wheel lifts off: (M + m) g d
    / ((M + m) r + M l + I/r) (:func:`twr.hardware.contact_turning.liftoff_turn_rate` at 1 m/s)."""
    return liftoff_turn_rate(params, 1.0)


def check_liftoff(params: RobotParams, speed: float, yaw_rate: float, where: str) -> None:
    """A ``ValueError`` (``where`` names the reference) when the steady turn of ``speed`` (m/s)
    and ``yaw_rate`` (rad/s) lifts the inner wheel, with the range of the yaw rate there."""
    limit = liftoff_turn_rate(params, speed)
    if not abs(yaw_rate) < limit:
        raise ValueError(
            f"{where} yaw rate must be in (-{limit:.6g}, {limit:.6g}) rad/s at speed "
            f"{speed:g} m/s (the inner wheel lifts off at {limit:.6g} rad/s); got {yaw_rate:g}"
        )


def _checked_pair(speed, yaw_rate, where: str) -> tuple[float, float]:
    speed = finite_real(speed, f"{where} speed", "m/s")
    yaw_rate = finite_real(yaw_rate, f"{where} yaw rate", "rad/s")
    if abs(speed) > SPEED_LIMIT:
        raise ValueError(
            f"{where} speed must be in [-{SPEED_LIMIT:g}, {SPEED_LIMIT:g}] m/s; got {speed:g}"
        )
    if abs(yaw_rate) > YAW_RATE_LIMIT:
        raise ValueError(
            f"{where} yaw rate must be in [-{YAW_RATE_LIMIT:g}, {YAW_RATE_LIMIT:g}] rad/s; "
            f"got {yaw_rate:g}"
        )
    return speed, yaw_rate


class _TimeRun:
    """The run of a time reference: the same references for every member."""

    def __init__(self, reference, n: int):
        self.reference, self.n = reference, n

    def sample(self, t: float, states) -> ReferenceSample:
        speed, yaw_rate = self.reference.at(t)
        return ReferenceSample(
            np.full(self.n, speed), np.full(self.n, yaw_rate), np.zeros(self.n, bool)
        )


@dataclass(frozen=True)
class ConstantReference:
    """A constant speed (m/s) and yaw rate (rad/s, + to the left)."""

    speed: float = 0.0
    yaw_rate: float = 0.0
    period = None

    def __post_init__(self) -> None:
        speed, yaw_rate = _checked_pair(self.speed, self.yaw_rate, "the reference")
        object.__setattr__(self, "speed", speed)
        object.__setattr__(self, "yaw_rate", yaw_rate)

    def at(self, t) -> tuple[float, float]:
        """(speed m/s, yaw rate rad/s) at the time ``t`` (s)."""
        return self.speed, self.yaw_rate

    def start(self, n: int) -> _TimeRun:
        """The run of ``n`` members."""
        return _TimeRun(self, n)

    def check(self, params: RobotParams) -> None:
        """Refuse a turn that lifts the inner wheel of ``params`` (:func:`check_liftoff`)."""
        check_liftoff(params, self.speed, self.yaw_rate, "the reference")

    def describe(self) -> dict:
        """The two references."""
        return {"kind": "constant", "speed_m_s": self.speed, "yaw_rate_rad_s": self.yaw_rate}


@dataclass(frozen=True, eq=False)
class ProfileReference:
    """Speed (m/s) and yaw rate (rad/s) at the times ``t`` (s, from 0, increasing), linear
    between them and held after the last (see the module); its errors name a point by its
    number, from 1 (a CSV file's errors of reading name its line)."""

    t: np.ndarray
    speed: np.ndarray
    yaw_rate: np.ndarray
    source: str = "the profile"
    period = None

    def __post_init__(self) -> None:
        t, speed, yaw = (
            np.array(a, dtype=float).reshape(-1) for a in (self.t, self.speed, self.yaw_rate)
        )
        where = self.source
        if not (len(t) == len(speed) == len(yaw) >= 1):
            raise ValueError(f"{where}: t, speed and yaw rate must have one length >= 1")
        for i in range(len(t)):
            _checked_pair(speed[i], yaw[i], f"{where}, point {i + 1}:")
            finite_real(t[i], f"{where}, point {i + 1}: t_s", "s")
        if t[0] != 0.0:
            raise ValueError(f"{where}: the first time must be 0 s; got {t[0]:g}")
        if np.any(np.diff(t) <= 0.0):
            i = int(np.flatnonzero(np.diff(t) <= 0.0)[0])
            raise ValueError(
                f"{where}, point {i + 2}: times must increase; got {t[i + 1]:g} after {t[i]:g}"
            )
        for name, value in (("t", t), ("speed", speed), ("yaw_rate", yaw)):
            value.setflags(write=False)
            object.__setattr__(self, name, value)

    def at(self, t) -> tuple[float, float]:
        """(speed m/s, yaw rate rad/s) at the time ``t`` (s)."""
        return float(np.interp(t, self.t, self.speed)), float(np.interp(t, self.t, self.yaw_rate))

    def start(self, n: int) -> _TimeRun:
        """The run of ``n`` members."""
        return _TimeRun(self, n)

    def check(self, params: RobotParams) -> None:
        """Refuse a profile that lifts the inner wheel somewhere: on each stretch between two
        rows v psidot is a quadratic in time, checked at its largest |v psidot|."""
        limit = liftoff_product(params)
        for i in range(len(self.t)):
            where = f"{self.source}, point {i + 1} (t = {self.t[i]:g} s):"
            check_liftoff(params, self.speed[i], self.yaw_rate[i], where)
        for i in range(len(self.t) - 1):
            v0, dv = self.speed[i], self.speed[i + 1] - self.speed[i]
            w0, dw = self.yaw_rate[i], self.yaw_rate[i + 1] - self.yaw_rate[i]
            # (v0 + dv x)(w0 + dw x) on x in [0, 1]: its vertex, where it lies inside
            curvature = dv * dw
            if curvature == 0.0:
                continue
            x = -(v0 * dw + w0 * dv) / (2.0 * curvature)
            if 0.0 < x < 1.0 and not abs((v0 + dv * x) * (w0 + dw * x)) < limit:
                t_x = self.t[i] + x * (self.t[i + 1] - self.t[i])
                v_x, w_x = v0 + dv * x, w0 + dw * x
                raise ValueError(
                    f"{self.source}, points {i + 1}-{i + 2}: at t = {t_x:.4g} s the interpolated "
                    f"speed {v_x:.4g} m/s and yaw rate {w_x:.4g} rad/s lift the inner wheel "
                    f"(|v psidot| must stay below {limit:.6g} m/s^2)"
                )

    def describe(self) -> dict:
        """Where it comes from, its rows and duration (s)."""
        return {
            "kind": "profile",
            "source": self.source,
            "rows": len(self.t),
            "duration_s": float(self.t[-1]),
        }


def load_profile(path: str | Path) -> ProfileReference:
    """The profile of a CSV or TOML reference file (see the module)."""
    names = ("t_s", "speed_m_s", "yaw_rate_rad_s")
    table = read_columns(path, "reference file", names, "profile")
    return ProfileReference(*table.T, source=f"reference file {path}")
