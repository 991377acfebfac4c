"""Tables of named numeric columns read from a CSV or a TOML file (the reference profiles of
:mod:`.references` and the paths of :mod:`.paths`).

A CSV file has a header row naming the columns, then one row of numbers per point. A TOML file
has a table ``[<table>]`` holding one array per column. Either way every column must be there,
nothing else, every value a finite number, and at most :data:`MAX_ROWS` rows; every problem is a
one-line ``ValueError`` naming the file and the row or key.
"""

from __future__ import annotations

import csv
import io
import math
import numbers
from pathlib import Path

import numpy as np

from twr.params import read_text, read_toml

__all__ = ["MAX_ROWS", "read_columns"]

#: Most rows of a table (a path of 10 km at 0.1 m spacing).
MAX_ROWS = 100_000


def read_columns(path: str | Path, what: str, names: tuple[str, ...], table: str) -> np.ndarray:
    """The (rows, len(names)) array of the CSV (``.csv``) or TOML (``.toml``) file ``path``;
    ``what`` names the file in errors and ``table`` is the TOML table holding the columns."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix == ".csv":
        rows = _csv_rows(read_text(path, what), f"{what} {path}", names)
    elif suffix == ".toml":
        rows = _toml_rows(read_toml(path, what), f"{what} {path}", names, table)
    else:
        raise ValueError(f"{what} {path} must end in .csv or .toml; got {path.name!r}")
    if not rows:
        raise ValueError(f"{what} {path} has no rows of {', '.join(names)}")
    if len(rows) > MAX_ROWS:
        raise ValueError(f"{what} {path} has {len(rows)} rows, more than {MAX_ROWS}")
    return np.array(rows, dtype=float).reshape(len(rows), len(names))


def _csv_rows(text: str, where: str, names: tuple[str, ...]) -> list[list[float]]:
    reader = csv.reader(io.StringIO(text))
    header = next(reader, None)
    if header is None or [h.strip() for h in header] != list(names):
        raise ValueError(f"{where}: the first row must be the header {','.join(names)}")
    rows = []
    for number, row in enumerate(reader, start=2):
        if not row or all(not cell.strip() for cell in row):
            continue  # a blank line
        if len(row) != len(names):
            raise ValueError(f"{where}, row {number}: needs {len(names)} values; got {len(row)}")
        values = []
        for name, cell in zip(names, row, strict=True):
            try:
                value = float(cell)
            except ValueError:
                value = math.nan
            if not math.isfinite(value):
                raise ValueError(
                    f"{where}, row {number}: {name} must be a finite number; got {cell.strip()!r}"
                )
            values.append(value)
        rows.append(values)
        if len(rows) > MAX_ROWS:
            break
    return rows


def _toml_rows(data: dict, where: str, names: tuple[str, ...], table: str) -> list[list[float]]:
    body = data.get(table)
    if not isinstance(body, dict) or set(data) != {table}:
        raise ValueError(
            f"{where} must hold one table [{table}] with the arrays {', '.join(names)}"
        )
    unknown = sorted(set(body) - set(names))
    missing = [n for n in names if n not in body]
    if unknown or missing:
        raise ValueError(
            f"{where}: [{table}] must have exactly the arrays {list(names)}; "
            f"missing {missing}, unknown {unknown}"
        )
    columns = []
    for name in names:
        column = body[name]
        if not isinstance(column, list):
            raise ValueError(f"{where}: {table}.{name} must be an array of numbers")
        if len(column) > MAX_ROWS:
            raise ValueError(f"{where}: {table}.{name} has more than {MAX_ROWS} values")
        for i, value in enumerate(column):
            ok = isinstance(value, numbers.Real) and not isinstance(value, bool)
            if not (ok and math.isfinite(value)):
                raise ValueError(
                    f"{where}: {table}.{name}[{i}] must be a finite number; got {value!r}"
                )
        columns.append(column)
    if len({len(c) for c in columns}) != 1:
        sizes = ", ".join(f"{n} {len(c)}" for n, c in zip(names, columns, strict=True))
        raise ValueError(f"{where}: the arrays of [{table}] must have one length; got {sizes}")
    return [list(row) for row in zip(*columns, strict=True)]
