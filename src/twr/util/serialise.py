"""JSON for results: numbers, arrays and NaN made JSON-safe, and back.

JSON has no NaN or infinity; a result's "not settled" (NaN) is written as ``null`` and read
back as NaN, so a metrics document survives a round trip. Floats are written with
:data:`SIGNIFICANT_DIGITS` significant digits, so that 0.086 reads as 0.086 and not as the
17-digit expansion of the double nearest to 86 * 0.001.
"""

from __future__ import annotations

import json
import math
import os
import tempfile
from pathlib import Path

import numpy as np

# 15 digits are exact for every decimal number of 15 digits and within 5e-16 relative of
# any double: far below every tolerance of the project, and free of representation noise.
SIGNIFICANT_DIGITS = 15

__all__ = [
    "SIGNIFICANT_DIGITS",
    "jsonable",
    "nan_for_null",
    "dumps",
    "write_json",
    "read_json",
    "value_text",
    "write_atomic",
    "atomic_path",
]


def value_text(x, spec: str = ".4g", key: str = "", unit: str = "") -> str:
    """A value as text for a reader: the number in ``spec`` followed by ``unit``, or, for a
    value that does not exist (None, NaN, infinite), "not settled" when ``key`` names a
    settling time and "none" otherwise; never "nan"."""
    if isinstance(x, bool | np.bool_):
        return str(bool(x))
    if x is None or (isinstance(x, float | np.floating) and not math.isfinite(x)):
        return "not settled" if "settl" in key else "none"
    if isinstance(x, int | float | np.integer | np.floating):
        return f"{x:{spec}}{unit}"
    return str(x)


def jsonable(value, exact: bool = False):
    """Make numbers, arrays and NaN JSON-safe (NaN and inf become null); floats keep
    :data:`SIGNIFICANT_DIGITS` digits, or every bit with ``exact`` (a cache)."""
    if isinstance(value, dict):
        return {k: jsonable(v, exact) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [jsonable(v, exact) for v in value]
    if isinstance(value, np.ndarray):
        return jsonable(value.tolist(), exact)
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float):
        if not math.isfinite(value):
            return None
        return value if exact else float(f"{value:.{SIGNIFICANT_DIGITS}g}")
    return value


def nan_for_null(value):
    """The inverse of :func:`jsonable` for numbers: every ``null`` becomes NaN."""
    if isinstance(value, dict):
        return {k: nan_for_null(v) for k, v in value.items()}
    if isinstance(value, list):
        return [nan_for_null(v) for v in value]
    return math.nan if value is None else value


def dumps(value, indent: int | None = 2, exact: bool = False) -> str:
    """``value`` as strict JSON text (NaN as null); ``exact`` keeps every bit of the floats."""
    return json.dumps(jsonable(value, exact), indent=indent, allow_nan=False)


def write_json(path: str | Path, value, indent: int = 2) -> None:
    """Write ``value`` as strict JSON (NaN as null) with a final newline, atomically."""
    write_atomic(path, dumps(value, indent) + "\n")


class atomic_path:
    """``with atomic_path(path) as tmp:`` write ``tmp`` (a fresh name in the same folder,
    ending like ``path`` so writers that go by the suffix pick the same format);
    on success it is renamed to ``path`` in one step, on an exception it is removed. A
    reader (or a crash) sees the old file or the whole new one, never a part."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)

    def __enter__(self) -> Path:
        fd, name = tempfile.mkstemp(
            dir=self.path.parent, prefix=f".{self.path.name}.", suffix=f".tmp{self.path.suffix}"
        )
        os.close(fd)
        self.tmp = Path(name)
        return self.tmp

    def __exit__(self, kind, value, trace) -> None:
        if kind is None:
            mask = os.umask(0)
            os.umask(mask)
            os.chmod(self.tmp, 0o666 & ~mask)
            os.replace(self.tmp, self.path)
        else:
            self.tmp.unlink(missing_ok=True)


def write_atomic(path: str | Path, data: str | bytes) -> None:
    """Write ``data`` (text as UTF-8) to ``path`` atomically (temporary name, then rename)."""
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as f:
            f.write(data.encode() if isinstance(data, str) else data)
            f.flush()
            os.fsync(f.fileno())


def read_json(path: str | Path):
    """Read a JSON file written by :func:`write_json` (``null`` numbers as NaN)."""
    return nan_for_null(json.loads(Path(path).read_text()))
