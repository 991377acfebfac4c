"""A sweep specification: a grid of scenarios (robot parameters x gains x starts x limits)
read from TOML, validated, and cut into chunks of consecutive rows.

Example (every value in SI or the unit its name carries)::

    [sweep]
    controller = "lfb"        # "lfb" or "lqr"
    gains = "designed"        # LFB gain preset: "designed" or "paper"
    design = "nominal"        # design on the base robot ("nominal") or on each swept one ("plant")
    plant = "paper"           # "paper" or "reaction" (default: the robot file's plant key)
    t_final_s = 10.0
    dt_s = 0.002
    chunk_size = 256          # rows per chunk; each chunk is C-engine batches

    [robot]                   # the base robot: a preset or a file, plus fixed overrides
    preset = "paper"

    [grid]                    # each a list; the sweep is their product
    M = [43.0, 60.0, 80.0]
    theta_tilde_deg = [30.0, 60.0, 86.0]
    pitch0_deg = [10.0, 30.0, 50.0]

Rows are ordered with the design axes (robot fields, gains, speed reference, torque limit)
outermost and the start axes innermost, whatever the order in the file, so that a chunk's
rows share few designs and run as few C batches.
"""

from __future__ import annotations

import hashlib
import json
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from twr.design import lfb_law
from twr.params import RobotParams, preset, read_text, whole_number
from twr.plants import PLANT_NAMES
from twr.robot import load_robot

#: The plant of a sweep that names none: the paper's, as every sweep before plants had.
DEFAULT_PLANT = PLANT_NAMES[0]

__all__ = [
    "DESIGN_AXES",
    "START_AXES",
    "AXIS_UNITS",
    "SweepSpec",
    "load_spec",
    "parse_spec",
    "MAX_ROWS",
    "MAX_CHUNKS",
]

#: Most rows of one sweep, and most chunks: checked before anything is allocated (a grid of
#: 5^13 rows died allocating its chunk set; 32^12 x 16 rows overflowed int64 to "0 rows").
MAX_ROWS = 10**10
MAX_CHUNKS = 10**6

_ROBOT_FIELDS = ("M", "m", "I", "Ip", "l", "r", "g")
#: Axes that change the plant or the controller (outer loops), with their units.
DESIGN_AXES = (*_ROBOT_FIELDS, "theta_tilde_deg", "speed_ref_m_s", "torque_limit_Nm")
#: Axes of the initial state (inner loops).
START_AXES = ("pitch0_deg", "pitch_rate0_deg_s", "speed0_m_s")
#: Unit of every axis (robot fields as in :class:`~twr.params.RobotParams`).
AXIS_UNITS = {
    **{k: v["unit"] for k, v in RobotParams.field_specs().items()},
    "theta_tilde_deg": "deg",
    "speed_ref_m_s": "m/s",
    "torque_limit_Nm": "N m (0: unlimited)",
    "pitch0_deg": "deg",
    "pitch_rate0_deg_s": "deg/s",
    "speed0_m_s": "m/s",
}
_DEFAULTS = {
    "theta_tilde_deg": 86.0,
    "speed_ref_m_s": 0.0,
    "torque_limit_Nm": 0.0,
    "pitch0_deg": 0.0,
    "pitch_rate0_deg_s": 0.0,
    "speed0_m_s": 0.0,
}
_SWEEP_KEYS = {
    "controller": ("lfb", "lqr"),
    "gains": ("designed", "paper"),
    "design": ("nominal", "plant"),
    "plant": PLANT_NAMES,
}


@dataclass(frozen=True)
class SweepSpec:
    """A validated sweep (build it with :func:`parse_spec` or :func:`load_spec`).

    Attributes
    ----------
    base : RobotParams
        The base robot (the nominal design's robot, and the plant of unswept fields).
    axes : dict of str -> tuple of float
        The swept axes in row order (outermost first), each with its values.
    controller, gains, design : str
        See the module example.
    plant : str
        The plant simulated and designed for (``[sweep] plant``, default the robot file's
        ``plant`` key, else "paper"); on the reaction plant the LFB law is the re-derived
        one (gains "designed" only).
    lqr_q, lqr_r : tuple and float
        LQR weights on (xdot - ref, theta, thetadot) and the torque (``controller="lqr"``).
    t_final, dt : float
        Horizon and RK4 step, s.
    chunk_size : int
        Rows per chunk.
    text : str
        The TOML it was read from (stored beside the results).
    """

    base: RobotParams
    axes: dict[str, tuple[float, ...]]
    controller: str = "lfb"
    gains: str = "designed"
    design: str = "nominal"
    plant: str = DEFAULT_PLANT
    lqr_q: tuple[float, float, float] = (1.0, 1.0e4, 1.0)
    lqr_r: float = 1.0e-2
    t_final: float = 10.0
    dt: float = 0.002
    chunk_size: int = 256
    text: str = field(default="", compare=False)

    @property
    def shape(self) -> tuple[int, ...]:
        """Length of each axis, in row order."""
        return tuple(len(v) for v in self.axes.values())

    @property
    def n_rows(self) -> int:
        """Rows of the whole sweep."""
        return math.prod(self.shape)  # Python integers: no overflow

    @property
    def n_chunks(self) -> int:
        """Chunks of the whole sweep."""
        return -(-self.n_rows // self.chunk_size)

    def chunk_rows(self, k: int) -> np.ndarray:
        """Row indices of chunk ``k``."""
        k = whole_number(k, "chunk k", high=self.n_chunks - 1)
        return np.arange(k * self.chunk_size, min((k + 1) * self.chunk_size, self.n_rows))

    def values(self, rows: np.ndarray) -> dict[str, np.ndarray]:
        """Every axis (swept or at its default) at the given rows, in its unit."""
        index = np.unravel_index(rows, self.shape) if self.axes else ()
        out = {}
        for name in (*DESIGN_AXES, *START_AXES):
            if name in self.axes:
                out[name] = np.asarray(self.axes[name])[index[list(self.axes).index(name)]]
            elif name in _ROBOT_FIELDS:
                out[name] = np.full(len(rows), getattr(self.base, name))
            else:
                out[name] = np.full(len(rows), _DEFAULTS[name])
        return out

    def digest(self) -> str:
        """Hash of what the results depend on (not of the TOML's comments or layout)."""
        data = {
            "base": self.base.to_dict(),
            "axes": self.axes,
            "controller": self.controller,
            "gains": self.gains,
            "design": self.design,
            "lqr": [list(self.lqr_q), self.lqr_r],
            "t_final": self.t_final,
            "dt": self.dt,
            "chunk_size": self.chunk_size,
        }
        if self.plant != DEFAULT_PLANT:  # the digests of the sweeps made before plants stay
            data["plant"] = self.plant
        return hashlib.sha256(json.dumps(data, sort_keys=True).encode()).hexdigest()[:16]


def _number(where: str, value, low: float = -math.inf, high: float = math.inf) -> float:
    # a TOML number only: true is not 1 and "43" is not 43
    number = math.nan
    if isinstance(value, int | float) and not isinstance(value, bool):
        number = float(value)
    if not (math.isfinite(number) and low <= number <= high):
        raise ValueError(f"{where} must be a finite number in [{low:g}, {high:g}]; got {value!r}")
    return number


def _axis_range(name: str) -> tuple[float, float]:
    if name in _ROBOT_FIELDS:
        spec = RobotParams.field_specs()[name]
        return spec["low"], spec["high"]
    return {
        "theta_tilde_deg": (0.0, 90.0),
        "speed_ref_m_s": (-50.0, 50.0),
        "torque_limit_Nm": (0.0, math.inf),
        "pitch0_deg": (-90.0, 90.0),
        "pitch_rate0_deg_s": (-1e4, 1e4),
        "speed0_m_s": (-50.0, 50.0),
    }[name]


def parse_spec(text: str, *, base_dir: Path | None = None) -> SweepSpec:
    """Validate a sweep TOML (see the module); errors name the key and its allowed values.
    A ``[robot] file`` is read relative to ``base_dir``."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"sweep spec is not valid TOML: {exc}") from None
    unknown = sorted(set(data) - {"sweep", "robot", "grid"})
    if unknown:
        raise ValueError(f"sweep spec: unknown tables {unknown}; allowed [sweep], [robot], [grid]")
    for table in ("sweep", "robot", "grid"):
        if not isinstance(data.get(table, {}), dict):
            raise ValueError(f"sweep spec: {table} must be a table [{table}]; got {data[table]!r}")
    sweep = dict(data.get("sweep", {}))
    allowed = {*_SWEEP_KEYS, "t_final_s", "dt_s", "chunk_size", "q", "r"}
    unknown = sorted(set(sweep) - allowed)
    if unknown:
        raise ValueError(f"[sweep]: unknown keys {unknown}; allowed {sorted(allowed)}")
    choices = {}
    for key, options in _SWEEP_KEYS.items():
        choices[key] = sweep.get(key, options[0])
        if not isinstance(choices[key], str) or choices[key] not in options:
            raise ValueError(f"[sweep] {key} must be one of {list(options)}; got {choices[key]!r}")
    t_final = _number("[sweep] t_final_s", sweep.get("t_final_s", 10.0), 1e-6, 1e5)
    dt = _number("[sweep] dt_s", sweep.get("dt_s", 0.002), 1e-7, t_final)
    chunk = sweep.get("chunk_size", 256)
    if not (isinstance(chunk, int) and not isinstance(chunk, bool) and 1 <= chunk <= 10**7):
        raise ValueError(f"[sweep] chunk_size must be an integer in [1, 1e7]; got {chunk!r}")
    q = sweep.get("q", [1.0, 1.0e4, 1.0])
    if not (isinstance(q, list) and len(q) == 3):
        raise ValueError(f"[sweep] q must be a list of 3 numbers >= 0; got {q!r}")
    q = tuple(_number("[sweep] q", v, 0.0) for v in q)
    r = _number("[sweep] r", sweep.get("r", 1e-2), 1e-300)

    robot = dict(data.get("robot", {}))
    if "file" in robot and "preset" in robot:
        raise ValueError("[robot]: give preset or file, not both")
    plant = DEFAULT_PLANT
    if "file" in robot:
        name = robot.pop("file")
        if not isinstance(name, str):
            raise ValueError(f"[robot] file must be a path (a string); got {name!r}")
        path = Path(name)
        path = path if path.is_absolute() or base_dir is None else base_dir / path
        loaded = load_robot(path)  # read and validated once
        base, plant = loaded.params, loaded.plant.name
    else:
        base = preset(robot.pop("preset", "paper"))
    if "plant" in sweep:  # given beside the grid, it wins over the robot file's
        plant = choices["plant"]
    unknown = sorted(set(robot) - set(_ROBOT_FIELDS))
    if unknown:
        raise ValueError(f"[robot]: unknown keys {unknown}; allowed preset, file, {_ROBOT_FIELDS}")
    base = base.replace(**robot) if robot else base

    grid = data.get("grid", {})
    unknown = sorted(set(grid) - set(DESIGN_AXES) - set(START_AXES))
    if unknown:
        raise ValueError(
            f"[grid]: unknown axes {unknown}; allowed {list(DESIGN_AXES + START_AXES)}"
        )
    presets = lfb_law(plant).presets if choices["controller"] == "lfb" else {}
    if choices["controller"] == "lfb" and choices["gains"] not in presets:
        raise ValueError(
            f"[sweep] gains must be {' or '.join(map(repr, presets))} on the {plant} plant "
            "(its LFB law)"
        )
    if choices["controller"] == "lqr" and "theta_tilde_deg" in grid:
        raise ValueError("[grid] theta_tilde_deg applies to controller = 'lfb' only")
    axes = {}
    for name in (*DESIGN_AXES, *START_AXES):
        if name not in grid:
            continue
        values = grid[name]
        if not (isinstance(values, list) and values):
            raise ValueError(f"[grid] {name} must be a non-empty list; got {values!r}")
        if len(values) > MAX_ROWS:
            raise ValueError(f"[grid] {name} has {len(values)} values; at most {MAX_ROWS}")
        low, high = _axis_range(name)
        axes[name] = tuple(
            _number(f"[grid] {name} ({AXIS_UNITS[name]})", v, low, high) for v in values
        )
        if name in _ROBOT_FIELDS and min(axes[name]) <= low:
            raise ValueError(f"[grid] {name} must be > {low:g} {AXIS_UNITS[name]}")
        if name == "theta_tilde_deg" and not all(0 < v < 90 for v in axes[name]):
            raise ValueError("[grid] theta_tilde_deg must be in (0, 90) deg")
    rows = math.prod(len(v) for v in axes.values())
    if rows > MAX_ROWS or -(-rows // chunk) > MAX_CHUNKS:
        raise ValueError(
            f"[grid] gives {rows:.4g} rows in {-(-rows // chunk):.4g} chunks of {chunk}; a sweep "
            f"has at most {MAX_ROWS:.0e} rows and {MAX_CHUNKS:.0e} chunks (raise [sweep] "
            "chunk_size or split the grid)"
        )
    return SweepSpec(
        base=base,
        axes=axes,
        controller=choices["controller"],
        gains=choices["gains"],
        design=choices["design"],
        plant=plant,
        lqr_q=q,
        lqr_r=r,
        t_final=t_final,
        dt=dt,
        chunk_size=chunk,
        text=text,
    )


def load_spec(path: str | Path) -> SweepSpec:
    """Read and validate a sweep TOML file."""
    path = Path(path)
    return parse_spec(read_text(path, "sweep spec"), base_dir=path.parent)
