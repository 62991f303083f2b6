"""Progress on stderr for the long commands (``simulate``, ``reproduce``, ``examples``): one
line redrawn in place, only on a terminal (a log file or a pipe gets nothing) and never with
``--quiet``."""

from __future__ import annotations

import sys
import time
from typing import TextIO


class Progress:
    """``progress(k, total)`` redraws ``label [#####     ]  42.0%`` at most every 0.2 s;
    :meth:`note` shows a phase (``building the c controller``) on the same line."""

    def __init__(self, label: str, enabled: bool | None = None, stream: TextIO | None = None):
        self.stream = stream or sys.stderr
        self.enabled = self.stream.isatty() if enabled is None else enabled
        self.label = label
        self._last = -1.0
        self._shown = False

    def note(self, text: str) -> None:
        if self.enabled:
            self._write(f"{self.label}: {text}")

    def __call__(self, k: int, total: int) -> None:
        if not self.enabled:
            return
        now = time.perf_counter()
        if k < total and now - self._last < 0.2:
            return
        self._last = now
        frac = k / max(total, 1)
        self._write(f"{self.label} [{'#' * int(30 * frac):<30}] {100 * frac:5.1f}%")
        if k >= total:
            self.close()

    def close(self) -> None:
        if self._shown:
            self.stream.write("\n")
            self.stream.flush()
            self._shown = False

    def _write(self, text: str) -> None:
        self.stream.write(f"\r{text}\033[K")
        self.stream.flush()
        self._shown = True


def quiet_progress(label: str) -> Progress:
    return Progress(label, enabled=False)
