"""Where an arena's finished work lives: one JSON file per finished unit (a contender's
nominal metrics, its cost, its tuning search, or one perturbation kind), written
atomically as it finishes, so a killed run loses only the units in flight and a rerun with
``resume`` computes only the missing ones.

Layout::

    DIR/manifest.json          the setup's digest and the code version
    DIR/units/<digest>.json    one finished unit: its key and its result
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

from twr.util.serialise import dumps, read_json, write_atomic

__all__ = ["UnitStore", "unit_digest"]


def unit_digest(key: dict) -> str:
    """The file name of a unit (a hash of its key)."""
    return hashlib.sha256(json.dumps(key, sort_keys=True).encode()).hexdigest()[:20]


class UnitStore:
    """The folder ``out`` of one arena setup (``setup_key``: robot, plant, sizes, code
    version). A folder of another setup is refused; without ``resume`` a folder that holds
    finished units is refused too (they would be silently reused or lost)."""

    def __init__(self, out: str | Path, setup_key: dict, resume: bool):
        self.root = Path(out)
        self.units = self.root / "units"
        manifest = self.root / "manifest.json"
        digest = unit_digest(setup_key)
        if manifest.is_file():
            old = read_json(manifest).get("setup_digest")
            if old != digest:
                raise ValueError(
                    f"--out {out} holds an arena of another setup (robot, plant, size or code "
                    "version): give another folder"
                )
            if not resume and any(self.units.glob("*.json")):
                raise ValueError(
                    f"--out {out} holds finished runs of this arena: give --resume to continue "
                    "it, or another folder"
                )
        self.units.mkdir(parents=True, exist_ok=True)
        write_atomic(manifest, dumps({"setup_digest": digest, "setup": setup_key}) + "\n")

    def get(self, key: dict):
        """The stored result of the unit ``key``, or None."""
        path = self.units / f"{unit_digest(key)}.json"
        if not path.is_file():
            return None
        try:  # null stays None: "not applicable" must not come back as a NaN score
            saved = json.loads(path.read_text())
        except (OSError, ValueError):  # a damaged file is recomputed
            return None
        return saved["result"] if saved.get("key") == json.loads(json.dumps(key)) else None

    def put(self, key: dict, result) -> None:
        write_atomic(
            self.units / f"{unit_digest(key)}.json",
            dumps({"key": key, "result": result}, exact=True) + "\n",
        )
