"""Processes a whole session off the GUI thread, with progress and Cancel."""

from __future__ import annotations

import threading

from PySide6.QtCore import QObject, Signal, Slot

from chromocap.errors import ChromocapError
from chromocap.session.processing import Cancelled, open_session, process_session, write_outputs
from chromocap.session.session import Session


class ProcessWorker(QObject):
    """Processes a session and writes its outputs into SESSION/out.

    Emits `progressed(done, total)`, then one of `finished(ProcessResult,
    written paths)`, `cancelled()` or `errored(message)`.
    """

    progressed = Signal(int, int)
    finished = Signal(object, object)
    cancelled = Signal()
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

    @Slot(object)
    def run(self, session: Session) -> None:
        try:
            opened = open_session(session)
            # Qt runs threads of its own: start worker processes fresh, never by fork.
            result = process_session(opened, progress=self.progressed.emit, stop=self._stop, start_method="spawn")
            written = write_outputs(result, session, session.folder / "out")
        except Cancelled:
            self.cancelled.emit()
        except ChromocapError as exc:
            self.errored.emit(str(exc))
        else:
            self.finished.emit(result, written)
