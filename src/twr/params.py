"""Physical parameters of a two-wheeled robot, in SI units, validated on construction.

The symbols follow eqs. 1-2 of the paper (Table I for the preset ``paper``). Derived groups
(a, delta, b and the time, speed and torque scales of the normalisation) are computed, never
stored, so they cannot drift from the parameters they come from.
"""

from __future__ import annotations

import math
import numbers
import tomllib
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path

import numpy as np

__all__ = [
    "RobotParams",
    "PRESETS",
    "preset",
    "load_params",
    "save_params",
    "check_fields",
    "finite_real",
    "whole_number",
    "real_values",
    "real_array",
    "check_reals",
    "table_values",
    "from_table",
    "HARDWARE_TABLES",
]


def _spec(unit: str, doc: str, low: float = 0.0, high: float = math.inf):
    return field(metadata={"unit": unit, "doc": doc, "low": low, "high": high})


def _turning_spec(unit: str, doc: str, low: float, high: float):
    """A field of the turning (3-D) model only: None (not given) is allowed, since the planar
    models do not use it and a planar robot file need not know it."""
    metadata = {"unit": unit, "doc": doc, "low": low, "high": high, "optional": True}
    # Not compared: equality and hash are those of the planar parameters, what to_dict() gives
    # and every planar caller rebuilds a robot from (compare turning_values() explicitly).
    return field(default=None, compare=False, metadata=metadata)


def finite_real(
    value,
    name: str,
    unit: str = "",
    *,
    positive: bool = False,
    low: float | None = None,
    high: float | None = None,
) -> float:
    """``value`` as a float: a real number (a bool or a string is none), finite, > 0 when
    ``positive`` and inside ``[low, high]`` when they are given; otherwise a ``ValueError``
    naming ``name``, the allowed range and ``unit``. The one check of a real number at the
    public boundary of the package."""
    number = math.nan
    if not isinstance(value, bool) and isinstance(value, numbers.Real):
        try:
            number = float(value)
        except OverflowError:  # an int beyond any double
            number = math.inf
    inside = (
        math.isfinite(number)
        and (not positive or number > 0.0)
        and (low is None or number >= low)
        and (high is None or number <= high)
    )
    if not inside:
        need = _real_range(positive, low, high)
        raise ValueError(f"{name} must be {need}{' ' + unit if unit else ''}; got {value!r}")
    return number


def _real_range(positive: bool, low: float | None, high: float | None) -> str:
    if high is not None and (positive or low is not None):
        opening = "(0" if positive and (low is None or low <= 0.0) else f"[{low:g}"
        return f"a finite number in {opening}, {high:g}]"
    if high is not None:
        return f"a finite number <= {high:g}"
    if low is not None and not (positive and low <= 0.0):
        return f"a finite number >= {low:g}"
    return "a finite number > 0" if positive else "a finite number"


def whole_number(value, name: str, *, low: int = 0, high: int | None = None) -> int:
    """``value`` as an int: an integer (a bool, a float or a string is none) in ``[low,
    high]`` (``high`` None: no upper bound); otherwise a ``ValueError`` naming ``name`` and
    the range."""
    integer = isinstance(value, numbers.Integral) and not isinstance(value, bool)
    if not (integer and low <= value and (high is None or value <= high)):
        span = f">= {low}" if high is None else f"in [{low}, {high}]"
        raise ValueError(f"{name} must be an integer {span}; got {value!r}")
    return int(value)


def check_reals(**values) -> None:
    """:func:`real_values` of each keyword's value, named by its keyword; sympy expressions
    pass too (the models' formulas are also evaluated symbolically, by the derivation tests)."""
    for name, value in values.items():
        real_values(value, name, symbolic=True)


def real_array(
    value, name: str, *, last: int | None = None, finite: bool = True, symbolic: bool = False
) -> np.ndarray:
    """``value`` as a float array: real numbers (no bool, string or None), finite when
    ``finite``, whose last axis has ``last`` entries when given (a (4,) state or an (N, 4)
    batch); otherwise a ``ValueError`` naming ``name``. ``symbolic``: objects (sympy
    expressions) are kept as they are, unchecked for finiteness."""
    real_values(value, name, symbolic=symbolic)
    if symbolic and np.asarray(value).dtype.kind == "O":
        array = np.asarray(value)
        finite = False
    else:
        array = np.asarray(value, dtype=float)
    if last is not None and (array.ndim == 0 or array.shape[-1] != last or array.size == 0):
        raise ValueError(f"{name} must have shape ({last},) or (N, {last}); got {array.shape}")
    if finite and not np.isfinite(array).all():
        bad = int(np.count_nonzero(~np.isfinite(array)))
        raise ValueError(
            f"{name} must be finite numbers; got {bad} NaN or inf of shape {array.shape}"
        )
    return array


def real_values(value, name: str, *, symbolic: bool = False):
    """``value`` itself when it is a real number or an array of them (of any shape; NaN and
    inf entries pass, as numpy carries them); a bool, a string, None or any other object is a
    ``ValueError`` naming ``name``. Cheap enough for the pure functions of states that the
    engines call at every step. ``symbolic`` also lets through arrays of objects (sympy
    expressions, for the derivation checks of a model), but not None or text."""
    if type(value) is float or (isinstance(value, np.ndarray) and value.dtype.kind in "fiu"):
        return value
    if isinstance(value, bool | np.bool_):
        raise ValueError(f"{name} must be real numbers; got {value!r}")
    try:
        kind = np.asarray(value).dtype.kind
    except (ValueError, TypeError):  # ragged sequences
        kind = "O"
    if kind not in "fiu" and not (symbolic and kind == "O" and value is not None):
        text = repr(value)
        shown = text if len(text) <= 40 and "\n" not in text else f"{type(value).__name__} {kind!r}"
        raise ValueError(f"{name} must be real numbers; got {shown}")
    return value


def check_fields(instance) -> None:
    """Validate every field of a frozen dataclass whose metadata has ``unit``, ``doc``,
    ``low`` and ``high`` (the range ``(low, high]``, or ``[low, high]`` when the metadata
    has ``closed=True``) and store it as a float; a ``ValueError`` names the field, its unit
    and the range. A field whose metadata has ``optional=True`` may also be None (not given)."""
    for f in fields(instance):
        value = getattr(instance, f.name)
        if value is None and f.metadata.get("optional", False):
            continue
        low, high, unit = f.metadata["low"], f.metadata["high"], f.metadata["unit"]
        closed = f.metadata.get("closed", False)
        allowed = f"a finite number in {'[' if closed else '('}{low:g}, {high:g}] {unit}"
        # A bool or a string is not a number here (True would silently be 1 kg).
        number = math.nan
        if not isinstance(value, bool) and isinstance(value, numbers.Real):
            number = float(value)
        above = number >= low if closed else number > low
        if not (math.isfinite(number) and above and number <= high):
            raise ValueError(
                f"{f.name} ({f.metadata['doc']}, {unit}) must be {allowed}; got {value!r}"
            )
        object.__setattr__(instance, f.name, number)


@dataclass(frozen=True)
class RobotParams:
    """Planar model parameters of a wheeled inverted pendulum (eqs. 1-2 of the paper).

    ``m`` and ``I`` are both wheels together (the total wheel mass and the total wheel
    inertia about the axle), as eq. 2 is written; the torque ``T`` of the controllers is the
    total torque of both motors.

    Parameters
    ----------
    M : float
        Body (intermediate body) mass, kg.
    m : float
        Mass of both wheels together, kg.
    I : float
        Moment of inertia of both wheels together about the axle (including gearbox and
        transmission), kg m^2.
    Ip : float
        Body moment of inertia about the axle-parallel axis through its centre of mass, kg m^2.
    l : float
        Height of the body's centre of mass above the axle, m.
    r : float
        Wheel radius, m.
    g : float
        Gravitational acceleration, m/s^2.
    d : float or None
        Half the track width: the distance from each wheel's centre (its contact line) to the
        robot's mid-plane, m. Turning model only (:mod:`twr.plants.turning`).
    Ixx : float or None
        Body moment of inertia about its roll axis (the body's forward axis, through its
        centre of mass), kg m^2. Turning model only.
    Izz : float or None
        Body moment of inertia about its yaw axis (the body's long axis, from the axle through
        its centre of mass, vertical when upright), kg m^2. Turning model only.
    Iwd : float or None
        Moment of inertia of both wheels together about a diameter through each wheel's centre
        (like ``m`` and ``I``, the sum of the two wheels), kg m^2. Turning model only.

    The four turning fields may be None (not given): the planar models (eqs. 1-2, the reaction
    plant) do not use them, :meth:`to_dict` leaves them out, and the turning model refuses a
    robot that lacks them, naming the missing ones (:meth:`require_turning`). Equality and
    hash compare the seven planar fields only (a robot rebuilt from ``to_dict()`` is equal to
    its source); compare :meth:`turning_values` where the turning fields matter.

    Raises
    ------
    ValueError
        If any value is not a finite number inside its allowed range; the message names the
        field, its unit and the range.
    """

    # Bounds span toy robots of a few grams to vehicles of tonnes; the lower ones keep every
    # derived group (a, b, the time, speed and torque scales) finite and nonzero in double.
    M: float = _spec("kg", "body mass", 1.0e-3, 1.0e4)
    m: float = _spec("kg", "mass of both wheels", 1.0e-4, 1.0e4)
    I: float = _spec("kg m^2", "inertia of both wheels about the axle", 1.0e-10, 1.0e3)
    Ip: float = _spec("kg m^2", "body inertia about its centre of mass", 1.0e-10, 1.0e4)
    l: float = _spec("m", "centre-of-mass height above the axle", 1.0e-3, 100.0)
    r: float = _spec("m", "wheel radius", 1.0e-3, 10.0)
    g: float = _spec("m/s^2", "gravitational acceleration", 0.1, 100.0)
    # The turning (3-D) model's fields, in the same span of robot sizes as the planar ones.
    d: float | None = _turning_spec("m", "half the track width, wheel centre to mid-plane",
                                    1.0e-3, 100.0)  # fmt: skip
    Ixx: float | None = _turning_spec("kg m^2", "body roll inertia about its centre of mass",
                                      1.0e-10, 1.0e4)  # fmt: skip
    Izz: float | None = _turning_spec("kg m^2", "body yaw inertia about its centre of mass",
                                      1.0e-10, 1.0e4)  # fmt: skip
    Iwd: float | None = _turning_spec("kg m^2", "inertia of both wheels about a diameter",
                                      1.0e-10, 1.0e3)  # fmt: skip

    def __post_init__(self) -> None:
        check_fields(self)

    # Derived groups of the normalisation (derivation section 2).
    @property
    def a(self) -> float:
        """Body inertia ratio Ip / (M l^2), dimensionless."""
        return self.Ip / (self.M * self.l**2)

    @property
    def delta(self) -> float:
        """Wheel-to-body mass ratio m / M, dimensionless."""
        return self.m / self.M

    @property
    def b(self) -> float:
        """Wheel inertia ratio I / (M r^2), dimensionless."""
        return self.I / (self.M * self.r**2)

    @property
    def time_scale(self) -> float:
        """Seconds per unit of normalised time, sqrt(l / g), s."""
        return math.sqrt(self.l / self.g)

    @property
    def speed_scale(self) -> float:
        """Metres per second per unit of normalised speed q', sqrt(g l), m/s."""
        return math.sqrt(self.g * self.l)

    @property
    def torque_scale(self) -> float:
        """Newton metres per unit of normalised input u, M g r, N m."""
        return self.M * self.g * self.r

    def derived(self) -> dict[str, float]:
        """The derived groups under the names the CLI and reports use."""
        return {
            "a": self.a,
            "delta": self.delta,
            "b": self.b,
            "time_scale_s": self.time_scale,
            "speed_scale_m_s": self.speed_scale,
            "torque_scale_Nm": self.torque_scale,
        }

    def to_dict(self, *, turning: bool = False) -> dict[str, float]:
        """The seven planar parameters, SI units, keyed by field name; with ``turning=True``
        the turning model's four too (None where not given)."""
        values = asdict(self)
        if turning:
            return values
        return {k: v for k, v in values.items() if k not in TURNING_FIELDS}

    def turning_values(self) -> dict[str, float | None]:
        """The turning model's fields (d, Ixx, Izz, Iwd), None where not given."""
        return {k: getattr(self, k) for k in TURNING_FIELDS}

    def require_turning(self, user: str) -> None:
        """A ``ValueError`` naming the turning fields this robot lacks, which ``user`` needs."""
        if None not in (self.d, self.Ixx, self.Izz, self.Iwd):  # the common case, cheaply
            return
        missing = [k for k, v in self.turning_values().items() if v is None]
        if missing:
            specs = RobotParams.field_specs(turning=True)
            units = ", ".join(f"{k} in {specs[k]['unit']}" for k in missing)
            raise ValueError(
                f"{user} needs the turning parameters {missing} of the robot ({units}); "
                "give them in the robot file, or base it on a preset"
            )

    def replace(self, **changes: float) -> RobotParams:
        """A copy with some fields changed (validated again)."""
        return RobotParams(**{**self.to_dict(turning=True), **changes})

    @staticmethod
    def field_specs(*, turning: bool = False) -> dict[str, dict]:
        """Unit, description and allowed open-closed range (low, high] of each planar field
        (those of :meth:`to_dict`); with ``turning=True`` of the turning fields too."""
        specs = {f.name: dict(f.metadata) for f in fields(RobotParams)}
        if turning:
            return specs
        return {k: v for k, v in specs.items() if k not in TURNING_FIELDS}


#: The fields of the turning (3-D) model only; the planar models ignore them.
TURNING_FIELDS = ("d", "Ixx", "Izz", "Iwd")

#: ``paper``: Table I of the paper, with g = 9.81 m/s^2. ``hobby``: a 1.4 kg robot on two
#: Pololu 37D 30:1 12 V gear motors (:data:`twr.hardware.motor.MOTOR_PRESETS` ``"pololu_37d_30"``)
#: and 90 mm wheels; its ``I`` is the wheels' 8.1e-5 kg m^2 plus the motors' reflected rotor
#: inertia 3.6e-3 kg m^2, its body a stated build (docs/hardware.md gives the parts).
#: The turning fields (docs/turning.md, "Parameters", says how each was chosen): the paper's
#: robot, which Table I does not give, as a uniform box body 0.40 m wide and 0.20 m deep whose
#: height (0.57 m) gives its Ip, on a 0.50 m track, its wheels uniform discs; the hobby robot
#: from the parts of its stated build on a 0.20 m track, its wheels the same discs as its I.
PRESETS: dict[str, RobotParams] = {
    "paper": RobotParams(
        M=43.0, m=2.80, I=0.09, Ip=1.30, l=0.19, r=0.20, g=9.81,
        d=0.25, Ixx=1.73, Izz=0.717, Iwd=0.028,
    ),
    "hobby": RobotParams(
        M=1.3, m=0.08, I=0.003681, Ip=0.0084, l=0.089, r=0.045, g=9.81,
        d=0.10, Ixx=0.0102, Izz=0.00185, Iwd=4.05e-5,
    ),
}  # fmt: skip


def preset(name: str) -> RobotParams:
    """A named parameter set; raises ``ValueError`` listing the known names."""
    try:
        return PRESETS[name]
    except KeyError:
        raise ValueError(f"preset must be one of {sorted(PRESETS)}; got {name!r}") from None


#: Largest robot or scenario file read, bytes (a real one is a few hundred; this stops
#: ``/dev/zero`` and other endless or huge inputs).
MAX_FILE_BYTES = 1 << 20

#: Tables of a robot file that describe its hardware, read by their own modules
#: (:func:`twr.hardware.motor.load_motor`, :func:`twr.hardware.instruments.load_instruments`), not
#: robot parameters.
HARDWARE_TABLES = ("motor", "sensors")

#: Gravity a robot file may leave out, m/s^2 (the paper's value).
STANDARD_GRAVITY = 9.81


def read_toml(path: str | Path, what: str) -> dict:
    """The table of a TOML file, read with a size limit; every way the file can be unreadable
    (missing, a folder, too large, not UTF-8, not TOML) is a ``ValueError`` naming it."""
    text = read_text(path, what)
    try:
        return tomllib.loads(text)
    except (tomllib.TOMLDecodeError, RecursionError) as exc:
        reason = str(exc) if isinstance(exc, tomllib.TOMLDecodeError) else "nested too deeply"
        raise ValueError(f"{what} {path} is not valid TOML: {reason}") from None


def read_text(path: str | Path, what: str) -> str:
    """The UTF-8 text of a regular file of at most :data:`MAX_FILE_BYTES`; a missing file, a
    folder, a FIFO or device, a larger file or one that is not UTF-8 is a ``ValueError``
    naming it (``what`` says what the file is)."""
    path = Path(path)
    try:
        if not path.is_file():
            kind = "is a folder" if path.is_dir() else "does not exist or is not a regular file"
            raise ValueError(f"{what} {path} {kind}")
        with path.open("rb") as handle:
            raw = handle.read(MAX_FILE_BYTES + 1)
    except OSError as exc:
        raise ValueError(f"{what} {path} cannot be read: {exc.strerror}") from None
    if len(raw) > MAX_FILE_BYTES:
        raise ValueError(f"{what} {path} is larger than {MAX_FILE_BYTES} bytes")
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ValueError(f"{what} {path} is not UTF-8 text (byte {exc.start})") from None


def table_values(
    data: dict, where: str, known: list[str], presets: dict, defaults: dict, hint: str
) -> dict:
    """The field values of a TOML table: every key of ``known`` (those of ``defaults`` may be
    left out), or ``base = "<preset>"`` (a key of ``presets``, objects with ``to_dict()``) plus
    the keys that differ from it. ``where`` starts every error; ``hint`` follows the missing
    keys. Unknown, missing and wrongly based keys are a one-line ``ValueError``."""
    data = dict(data)
    base = data.pop("base", None)
    unknown = sorted(set(data) - set(known))
    if unknown:
        raise ValueError(f"{where}unknown keys {unknown}; allowed {known + ['base']}")
    if base is not None:
        if not isinstance(base, str) or base not in presets:
            raise ValueError(f"{where}base must be one of {sorted(presets)}; got {base!r}")
        # every field of the preset (asdict: a robot preset's turning fields too)
        return {**asdict(presets[base]), **data}
    missing = [k for k in known if k not in data and k not in defaults]
    if missing:
        raise ValueError(f"{where}missing keys {missing} ({hint})")
    return {**defaults, **data}


def from_table(cls, data, where: str, what: str, presets: dict, defaults: dict, hint: str):
    """An instance of the validated dataclass ``cls`` from a TOML table (see
    :func:`table_values`); every error is one line starting with ``where``."""
    if not isinstance(data, dict):
        raise ValueError(f"{where}: {what} must be a table of parameters; got {data!r}")
    label = "" if what == "the robot" else f"{what} "
    known = [f.name for f in fields(cls)]
    values = table_values(data, f"{where}: {label}", known, presets, defaults, hint)
    try:
        return cls(**values)
    except ValueError as exc:
        raise ValueError(f"{where}: {label}{exc}") from None


def params_from_table(data: dict, where: str) -> RobotParams:
    """Robot parameters from a TOML table: all of M, m, I, Ip, l, r (g defaults to
    :data:`STANDARD_GRAVITY`; the turning model's d, Ixx, Izz, Iwd may be left out), or
    ``base = "<preset>"`` plus the keys that differ from it (the preset's turning values too).
    Missing or unknown keys and values that are not numbers are a ``ValueError``. A ``plant``
    key names the plant model, not a parameter: :func:`twr.plants.plant_of_table` reads it."""
    if isinstance(data, dict):
        data = {k: v for k, v in data.items() if k != "plant"}
    hint = 'give every parameter, or base = "paper" to start from the paper\'s robot'
    defaults = {"g": STANDARD_GRAVITY, **dict.fromkeys(TURNING_FIELDS)}
    return from_table(RobotParams, data, where, "the robot", PRESETS, defaults, hint)


def load_params(path: str | Path) -> RobotParams:
    """Read parameters from a TOML file with the field names as keys (SI units).

    Keys may sit at the top level or under a ``[robot]`` table. Every parameter but ``g``
    (default 9.81 m/s^2) must be given, unless ``base = "paper"`` names a preset whose values
    the file then changes; missing and unknown keys raise ``ValueError``.
    """
    where = f"robot file {path}"
    return params_from_table(robot_table(read_toml(path, "robot file"), where), where)


def robot_table(data: dict, where: str) -> dict:
    """The robot's keys of a parsed robot file: its ``[robot]`` table, or the top level but
    the hardware tables. A key beside a ``[robot]`` table (which would be ignored) is a
    ``ValueError`` naming it."""
    if "robot" not in data:
        return {k: v for k, v in data.items() if k not in HARDWARE_TABLES}
    stray = sorted(k for k in data if k not in ("robot", *HARDWARE_TABLES))
    if stray:
        raise ValueError(
            f"{where}: {', '.join(repr(k) for k in stray)} at the top level beside a "
            f"[robot] table: put the robot's keys inside [robot] (the other tables "
            f"allowed are {', '.join(f'[{t}]' for t in HARDWARE_TABLES)})"
        )
    return data["robot"]


def save_params(params: RobotParams, path: str | Path) -> None:
    """Write parameters as TOML under a ``[robot]`` table, with units as comments (the
    turning fields too, those given)."""
    specs = RobotParams.field_specs(turning=True)
    lines = ["[robot]"]
    for name, value in params.to_dict(turning=True).items():
        if value is None:
            continue
        lines.append(f"{name} = {value!r}  # {specs[name]['unit']}, {specs[name]['doc']}")
    Path(path).write_text("\n".join(lines) + "\n")
