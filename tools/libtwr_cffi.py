"""cffi build script of the extension ``twr._libtwr`` (out-of-line API mode).

It compiles the C library of ``csrc/`` (double precision; the files listed in
``csrc/sources.mk``) together with the generated wrapper; the declarations come from the
public header itself (the block between its ``cffi-begin`` and ``cffi-end`` markers), so
the binding cannot drift from the header.
``setup.py`` names this file in ``cffi_modules``, so a plain ``pip install`` builds it.
"""

from __future__ import annotations

import importlib.util
import re
import sys
from pathlib import Path

from cffi import FFI

ROOT = Path(__file__).resolve().parent.parent
HEADER = ROOT / "csrc" / "include" / "twr" / "twr.h"


def _csources():
    """twr.sim.c.sources, loaded by path: the package is not installed while it is being built."""
    spec = importlib.util.spec_from_file_location(
        "_twr_csources", ROOT / "src/twr/sim/c/sources.py"
    )
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


SOURCES = _csources().library_sources(path=ROOT / "csrc" / "sources.mk")

#: Headers beside twr.h whose marked blocks the binding declares too (the reaction plant; the
#: sensors, estimators and motors of the sampled loop).
EXTRA_HEADERS = [ROOT / "csrc" / "include" / "twr" / h for h in ("twr_reaction.h", "twr_sensed.h")]


def header_declarations(text: str) -> str:
    """The cffi-readable declarations of the header: the marked block without comments
    and preprocessor lines, with ``twr_real`` fixed to double."""
    block = text.split("/* cffi-begin", 1)[1].split("/* cffi-end */", 1)[0]
    block = block.split("*/", 1)[1]
    block = re.sub(r"/\*.*?\*/", "", block, flags=re.S)
    lines = [ln for ln in block.splitlines() if not ln.lstrip().startswith("#")]
    return "typedef double twr_real;\n" + "\n".join(lines)


def extra_declarations(text: str) -> str:
    """The marked block of a header beside twr.h (twr_real is declared once, by twr.h's)."""
    return header_declarations(text).split("\n", 1)[1]


def compile_args() -> list[str]:
    if sys.platform == "win32":
        return []
    # ffp-contract=off keeps the operation order of the numpy reference (no fused
    # multiply-add); no-trapping-math lets the lane kernel's selections vectorise without
    # changing any result; target clones pick AVX-512/AVX2/SSE2 at load time.
    return ["-std=c99", "-O3", "-ffp-contract=off", "-fno-trapping-math", "-DTWR_TARGET_CLONES"]


ffibuilder = FFI()
ffibuilder.cdef(
    "\n".join(
        [header_declarations(HEADER.read_text())]
        + [extra_declarations(h.read_text()) for h in EXTRA_HEADERS]
    )
)
ffibuilder.set_source(
    "twr._libtwr",
    '#include "twr/twr.h"\n' + "".join(f'#include "twr/{h.name}"\n' for h in EXTRA_HEADERS),
    sources=[str((Path("csrc") / "src" / name).as_posix()) for name in SOURCES],
    include_dirs=["csrc/include"],
    extra_compile_args=compile_args(),
    libraries=[] if sys.platform == "win32" else ["m", "pthread"],
)

if __name__ == "__main__":
    ffibuilder.compile(verbose=True)
