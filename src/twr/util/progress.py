"""A small progress bar on stderr for long commands (``twr reproduce``)."""

from __future__ import annotations

import sys
import time

__all__ = ["Progress"]


class Progress:
    """A small progress bar on stderr: ``update(label)`` advances by one step."""

    def __init__(self, total: int, enabled: bool = True, width: int = 28) -> None:
        self.total, self.done, self.enabled, self.width = total, 0, enabled, width
        self.start = time.perf_counter()
        self._draw("starting")

    def _draw(self, label: str) -> None:
        if not self.enabled:
            return
        filled = int(self.width * self.done / max(self.total, 1))
        bar = "#" * filled + "-" * (self.width - filled)
        elapsed = time.perf_counter() - self.start
        sys.stderr.write(f"\r[{bar}] {self.done}/{self.total} {elapsed:6.1f} s  {label:<34}")
        sys.stderr.flush()

    def update(self, label: str) -> None:
        self.done += 1
        self._draw(label)

    def note(self, label: str) -> None:
        self._draw(label)

    def close(self) -> None:
        if self.enabled:
            sys.stderr.write("\n")
            sys.stderr.flush()
