"""The plant codes written by hand outside Python (libtwr's ``twr_plant_kind``, the page's
``PLANTS`` of web/src/js/engine.js and the plant slot of the wasm argument layout) equal the
codes of the Python plants (:data:`twr.plants.PLANT_CODES`): a drift fails here."""

from __future__ import annotations

import importlib.util
import re
from pathlib import Path

from twr.plants import PLANT_CODES, PLANTS

ROOT = Path(__file__).resolve().parents[1]


def test_every_c_plant_is_a_python_plant():
    assert PLANT_CODES == {n: p.code for n, p in PLANTS.items() if p.code is not None}
    assert sorted(PLANT_CODES.values()) == list(range(len(PLANT_CODES)))


def test_libtwr_enum_equals_the_python_codes():
    header = (ROOT / "csrc" / "include" / "twr" / "twr.h").read_text()
    body = re.search(r"typedef enum twr_plant_kind \{(.*?)\} twr_plant_kind;", header, re.S)
    assert body is not None, "twr_plant_kind not found in twr/twr.h"
    codes = {n.lower(): int(v) for n, v in re.findall(r"TWR_PLANT_(\w+)\s*=\s*(\d+)", body[1])}
    assert codes == PLANT_CODES


def test_page_engine_codes_equal_the_python_codes():
    js = (ROOT / "web" / "src" / "js" / "engine.js").read_text()
    table = re.search(r"export const PLANTS = \{([^}]*)\};", js)
    assert table is not None, "PLANTS not found in web/src/js/engine.js"
    codes = {n: int(v) for n, v in re.findall(r"(\w+)\s*:\s*(\d+)", table[1])}
    assert codes == PLANT_CODES


def test_wasm_plant_slot_names_each_code():
    path = ROOT / "web" / "tools" / "web_abi.py"
    spec = importlib.util.spec_from_file_location("web_abi", path)
    abi = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(abi)
    (doc,) = [d for name, _, n, d in abi.entries() if name == "PLANT" and n == 1]
    for name, code in PLANT_CODES.items():
        assert f"{code} {name}" in doc
    glue = (ROOT / "web" / "wasm" / "twr_web.c").read_text()
    for name in PLANT_CODES:  # the glue accepts every plant of the library
        assert f"TWR_PLANT_{name.upper()}" in glue
