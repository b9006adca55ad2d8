"""What every long-running worker shares: progress, errors, and a stop flag."""

from __future__ import annotations

import threading

from PySide6.QtCore import QObject, Signal


class CancellableWorker(QObject):
    """A worker whose job can be stopped from any thread.

    Emits `progressed(done, total)` while working and `errored(message)` on a
    user-facing error; subclasses add their own finished signals.
    """

    progressed = Signal(int, int)
    errored = Signal(str)

    def __init__(self) -> None:
        super().__init__()
        self._stop = threading.Event()

    def cancel(self) -> None:
        """Ask a running or queued job to stop (safe from any thread)."""
        self._stop.set()

    def reset(self) -> None:
        """Clear an earlier cancel; call before queueing a new job."""
        self._stop.clear()
