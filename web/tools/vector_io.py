"""What every writer of the page's vectors shares (gen_web_vectors.py, reaction_vectors.py,
feedback_vectors.py): numbers as JSON-ready lists, the random physical states at which
the laws are sampled, and the drift check of a regenerated file."""

from __future__ import annotations

import importlib.util
import re
from pathlib import Path

import numpy as np

from twr.params import RobotParams


def floats(a) -> list:
    """The numbers of ``a``, flattened, as Python floats."""
    return [float(v) for v in np.asarray(a, dtype=float).reshape(-1)]


def rows(a) -> list:
    """The rows of the 2-d ``a`` as lists of floats."""
    return [floats(r) for r in np.asarray(a, dtype=float)]


def random_states(p: RobotParams, rng: np.random.Generator, n: int, pitch_max: float):
    """``n`` physical states of the robot ``p`` (x, xdot, theta, thetadot) drawn uniformly in
    a normalised box (q in [-1, 1], q' in [-2, 2], theta in +-``pitch_max`` rad, theta' in
    [-3, 3]), and a speed reference for each (0, 0.4 or -1 m/s)."""
    states = np.column_stack(
        [
            rng.uniform(-1, 1, n),
            rng.uniform(-2, 2, n) * p.speed_scale,
            rng.uniform(-pitch_max, pitch_max, n),
            rng.uniform(-3, 3, n) / p.time_scale,
        ]
    )
    return states, rng.choice([0.0, 0.4, -1.0], n)


def tolerances():
    """tests/tolerances.py, the one table of the suite's tolerances."""
    path = Path(__file__).resolve().parents[2] / "tests" / "tolerances.py"
    spec = importlib.util.spec_from_file_location("tolerances", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _numbers(value) -> list | None:
    """The numbers of a (nested) list of numbers, flattened; None for anything else."""
    if isinstance(value, bool) or not isinstance(value, (int, float, list)):
        return None
    if not isinstance(value, list):
        return [float(value)]
    out = []
    for v in value:
        part = _numbers(v)
        if part is None:
            return None
        out += part
    return out


#: Arrays measured against one scale: a pole's real and imaginary parts.
SHARED_SCALE = (("eig_re", "eig_im"),)


def drift(committed, fresh, tolerance_of, path: str = "") -> list[str]:
    """Where the JSON value ``fresh`` moved from ``committed``: the same keys, lengths and
    non-numeric values, and each number within ``tolerance_of(path)`` (0: bit for bit) of the
    committed one relative to the largest entry of its array. ``path`` names an entry as
    ``section.key[].key`` (list indices dropped), as the tolerance table matches it."""
    if isinstance(committed, dict) and isinstance(fresh, dict):
        if committed.keys() != fresh.keys():
            return [f"{path}: keys {sorted(committed)} became {sorted(fresh)}"]
        scales = {}
        for group in SHARED_SCALE:
            parts = [_numbers(committed.get(k)) for k in group if k in committed]
            if len(parts) == len(group) and all(p is not None for p in parts):
                scale = max((abs(v) for p in parts for v in p if np.isfinite(v)), default=0.0)
                scales.update({k: scale for k in group})
        out = []
        for key in committed:
            sub = f"{path}.{key}" if path else key
            out += _drift_value(committed[key], fresh[key], tolerance_of, sub, scales.get(key))
        return out
    return _drift_value(committed, fresh, tolerance_of, path, None)


def _drift_value(committed, fresh, tolerance_of, path, scale) -> list[str]:
    a, b = _numbers(committed), _numbers(fresh)
    if a is None or b is None:
        if isinstance(committed, list) and isinstance(fresh, list):
            if len(committed) != len(fresh):
                return [f"{path}: {len(committed)} entries became {len(fresh)}"]
            pairs = zip(committed, fresh, strict=True)
            return [p for u, v in pairs for p in drift(u, v, tolerance_of, path + "[]")]
        if isinstance(committed, dict):
            return drift(committed, fresh, tolerance_of, path)
        return [] if committed == fresh else [f"{path}: {committed!r} became {fresh!r}"]
    if len(a) != len(b) or type(committed) is not type(fresh):
        return [f"{path}: {committed!r} became {fresh!r}"]
    tol = tolerance_of(path)
    if tol == 0.0:
        return [] if a == b or np.array_equal(a, b, equal_nan=True) else [f"{path}: moved"]
    a, b = np.asarray(a), np.asarray(b)
    if not np.array_equal(np.isfinite(a), np.isfinite(b)):
        return [f"{path}: finite entries changed"]
    finite = np.isfinite(a)
    if scale is None:
        scale = float(np.max(np.abs(a[finite]), initial=0.0))
    moved = float(np.max(np.abs(a[finite] - b[finite]), initial=0.0))
    if moved > tol * scale or not np.array_equal(a[~finite], b[~finite]):
        return [f"{path}: moved by {moved:.3g} (allowed {tol:g} of {scale:.3g})"]
    return []


def tolerance_table(patterns: list[tuple[str, str]]):
    """``tolerance_of(path)`` for :func:`drift` from (pattern, name in tests/tolerances.py)
    pairs, first match first, ``*`` matching anything; a path no pattern matches is bit for
    bit."""
    tol = tolerances()
    table = [
        (re.compile(re.escape(p).replace(r"\*", ".*") + "$"), getattr(tol, name))
        for p, name in patterns
    ]

    def tolerance_of(path: str) -> float:
        return next((t for pattern, t in table if pattern.match(path)), 0.0)

    return tolerance_of
