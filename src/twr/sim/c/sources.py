"""Where the C sources of libtwr are and which files each build uses.

The lists live in one file, ``csrc/sources.mk``, read by the C and web Makefiles, the cffi
build (``tools/libtwr_cffi.py`` loads this module by path) and the package (``export-c``,
the benchmark). This module imports nothing from ``twr`` so that the build can use it
before the package is installed.
"""

from __future__ import annotations

import re
from pathlib import Path

__all__ = [
    "csrc_dir",
    "source_lists",
    "library_sources",
    "controller_sources",
    "ToolMissing",
    "tool_csrc_dir",
]

_ASSIGN = re.compile(r"^([A-Z_]+)\s*:?=\s*(.*)$")


def csrc_dir() -> Path:
    """The C sources of libtwr: csrc/ of the source tree the package runs from (an editable
    install), else the copy a wheel ships under twr/_shipped/csrc.

    Raises
    ------
    FileNotFoundError
        When neither exists (an install without the sources).
    """
    package = Path(__file__).resolve().parents[2]  # the twr package
    for here in (package.parents[1] / "csrc", package / "_shipped" / "csrc"):
        if (here / "sources.mk").is_file() and (here / "include" / "twr" / "twr.h").is_file():
            return here
    raise FileNotFoundError(
        "the C sources of libtwr are neither in a source checkout nor shipped with this "
        "install; reinstall from the source tree (pip install .)"
    )


class ToolMissing(RuntimeError):
    """A compiler or tool a benchmark needs is not installed (the message says how)."""


def tool_csrc_dir() -> Path:
    """:func:`csrc_dir` for the benchmarks: without the sources, :class:`ToolMissing`."""
    try:
        return csrc_dir()
    except FileNotFoundError as exc:
        raise ToolMissing(str(exc)) from None


def source_lists(path: Path | None = None) -> dict[str, list[str]]:
    """Every ``NAME := files`` list of ``sources.mk`` (file names relative to csrc/src)."""
    text = (path or csrc_dir() / "sources.mk").read_text()
    lists = {}
    for line in text.replace("\\\n", " ").splitlines():
        match = _ASSIGN.match(line.strip())
        if match:
            lists[match.group(1)] = match.group(2).split()
    return lists


def library_sources(threads: bool = True, path: Path | None = None) -> list[str]:
    """The .c files of the library: the core, plus the POSIX-thread driver when ``threads``."""
    lists = source_lists(path)
    return lists["TWR_CORE_SRCS"] + (lists["TWR_THREAD_SRCS"] if threads else [])


def controller_sources(path: Path | None = None) -> list[str]:
    """The files an exported controller needs (sources and the internal header)."""
    return source_lists(path)["TWR_CONTROLLER_SRCS"]
