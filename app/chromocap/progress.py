"""A terminal progress bar for long CLI commands (no Qt, no dependencies)."""

from __future__ import annotations

import sys
import time
from typing import TextIO


class ProgressBar:
    """Draws `label [#####.....]  42%  126/300  3.1 s` on one terminal line.

    On a non-terminal stream (a log, CI) it prints a line every 10 % instead.
    Call it with (done, total); thread-safe enough for counters that only grow.
    """

    def __init__(self, label: str, stream: TextIO | None = None, width: int = 30) -> None:
        self.label = label
        self.stream = stream or sys.stderr
        self.width = width
        self._start = time.monotonic()
        self._last_draw = 0.0
        self._last_decile = -1
        self._tty = hasattr(self.stream, "isatty") and self.stream.isatty()
        self._finished = False

    def __call__(self, done: int, total: int) -> None:
        if self._finished:
            return
        total = max(total, 1)
        share = min(max(done / total, 0.0), 1.0)
        now = time.monotonic()
        if self._tty:
            if done < total and now - self._last_draw < 0.05:
                return
            self._last_draw = now
            filled = int(round(share * self.width))
            bar = "#" * filled + "." * (self.width - filled)
            self.stream.write(f"\r{self.label} [{bar}] {share:4.0%}  {done}/{total}  {now - self._start:.1f} s")
            self.stream.flush()
        else:
            decile = int(share * 10)
            if decile > self._last_decile:
                self._last_decile = decile
                self.stream.write(f"{self.label}: {share:.0%} ({done}/{total})\n")
                self.stream.flush()
        if done >= total:
            self.finish()

    def finish(self) -> None:
        """End the bar's line."""
        if not self._finished and self._tty:
            self.stream.write("\n")
            self.stream.flush()
        self._finished = True
