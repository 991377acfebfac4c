"""Where a sweep's results live: one Parquet file per finished chunk, and the spec and the
code version beside them.

Layout of the output directory::

    DIR/spec.toml                  the spec as given
    DIR/manifest.json              spec digest, code version, rows, chunks, columns
    DIR/chunks/chunk-000042.parquet

A chunk file is written to a temporary name and renamed into place (an atomic rename on
POSIX), so a chunk is either complete or absent: a run killed at any moment leaves no partial
chunk, a rerun recomputes exactly the absent ones, and a chunk computed twice replaces itself
with the same rows, never adding any.
"""

from __future__ import annotations

import json
import os
import re
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from twr.interop.sweep.compute import COLUMNS
from twr.interop.sweep.spec import SweepSpec

__all__ = ["SweepStore", "read_rows"]

#: The name of a chunk file (anything else in chunks/ is not a chunk: it is left alone).
_CHUNK_NAME = re.compile(r"chunk-(\d{6,})\.parquet")


class SweepStore:
    """The output directory of one sweep.

    Parameters
    ----------
    out : path
        The directory (created if needed).
    spec : SweepSpec
    code_version : str
        Version of the code computing the rows; a directory written by another spec or
        another code version is refused (its rows would not be comparable).
    """

    def __init__(self, out: str | Path, spec: SweepSpec, code_version: str) -> None:
        self.root = Path(out)
        self.spec = spec
        self.code_version = code_version
        self.chunks = self.root / "chunks"
        manifest = {
            "spec_digest": spec.digest(),
            "code_version": code_version,
            "n_rows": spec.n_rows,
            "n_chunks": spec.n_chunks,
            "chunk_size": spec.chunk_size,
            "columns": list(COLUMNS),
        }
        path = self.root / "manifest.json"
        if path.exists() or path.is_symlink():
            old = _manifest(path)
            for key in ("spec_digest", "code_version"):
                if old.get(key) != manifest[key]:
                    raise ValueError(
                        f"--out {self.root} holds a sweep with another {key.replace('_', ' ')} "
                        f"({old.get(key)}, this run: {manifest[key]}); use a new --out directory"
                    )
        self.chunks.mkdir(parents=True, exist_ok=True)
        _atomic_write(path, json.dumps(manifest, indent=1).encode())
        _atomic_write(self.root / "spec.toml", spec.text.encode())

    def path(self, k: int) -> Path:
        """File of chunk ``k``."""
        return self.chunks / f"chunk-{k:06d}.parquet"

    def done(self) -> set[int]:
        """Chunks whose file is present and holds the chunk's rows."""
        finished = set()
        for path in _chunk_files(self.chunks):
            k = int(_CHUNK_NAME.fullmatch(path.name).group(1))
            if k < self.spec.n_chunks and _rows_in(path) == len(self.spec.chunk_rows(k)):
                finished.add(k)
        return finished

    def write(self, k: int, columns: dict[str, np.ndarray]) -> None:
        """Store chunk ``k`` (atomically)."""
        table = pa.table({name: columns[name] for name in COLUMNS})
        meta = {
            b"twr.spec_digest": self.spec.digest().encode(),
            b"twr.code_version": self.code_version.encode(),
            b"twr.chunk": str(k).encode(),
        }
        table = table.replace_schema_metadata(meta)
        tmp = self.chunks / f".chunk-{k:06d}.{os.getpid()}.tmp"
        pq.write_table(table, tmp)
        os.replace(tmp, self.path(k))

    def read(self) -> dict[str, np.ndarray]:
        """Every finished row, sorted by row index, as named arrays."""
        return read_rows(self.root)


def read_rows(out: str | Path) -> dict[str, np.ndarray]:
    """Every finished row of the sweep in ``out``, sorted by row index, as named arrays
    (``pandas.read_parquet(out / "chunks")`` reads the same files)."""
    files = _chunk_files(Path(out) / "chunks")
    if not files:
        return {name: np.array([]) for name in COLUMNS}
    tables = []
    for f in files:
        try:
            tables.append(pq.read_table(f).select(list(COLUMNS)))
        except (OSError, KeyError, pa.ArrowException) as exc:
            raise ValueError(f"{f} is not a chunk of a twr sweep ({exc})") from None
    table = pa.concat_tables(tables)
    order = np.argsort(table.column("row").to_numpy())
    return {name: table.column(name).to_numpy()[order] for name in COLUMNS}


def _chunk_files(folder: Path) -> list[Path]:
    """The regular files of ``folder`` named like chunks, sorted (a folder, a symlink or a
    file of another name there is not a chunk)."""
    if not folder.is_dir():
        return []
    return sorted(
        p
        for p in folder.iterdir()
        if _CHUNK_NAME.fullmatch(p.name) and p.is_file() and not p.is_symlink()
    )


def _manifest(path: Path) -> dict:
    """The manifest a previous run wrote at ``path``; a ValueError naming it otherwise."""
    try:
        if path.is_symlink() or not path.is_file():
            raise ValueError("not a regular file")
        with path.open("rb") as f:
            data = json.loads(f.read(1 << 20).decode("utf-8"))
        if not isinstance(data, dict):
            raise ValueError("not a JSON object")
    except (OSError, ValueError) as exc:
        raise ValueError(
            f"{path} is not the manifest of a twr sweep ({exc}); use a new --out directory"
        ) from None
    return data


def _rows_in(path: Path) -> int:
    try:
        return pq.ParquetFile(path).metadata.num_rows
    except (OSError, pa.ArrowException):
        return -1


def _atomic_write(path: Path, data: bytes) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_bytes(data)
    os.replace(tmp, path)
