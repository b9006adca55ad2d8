"""Processes a whole session off the GUI thread, with progress and Cancel."""

from __future__ import annotations

from PySide6.QtCore import Signal, Slot

from chromocap.session.processing import open_session, process_session
from chromocap.session.results import write_outputs
from chromocap.session.session import Session
from chromocap.workers.cancellable import CancellableWorker


class ProcessWorker(CancellableWorker):
    """Processes a session and writes its outputs into SESSION/out.

    Emits `progressed(done, total)`, then one of `finished(ProcessResult,
    written paths)`, `cancelled()` or `errored(message)`.
    """

    finished = Signal(object, object)
    cancelled = Signal()

    @Slot(object)
    def run(self, session: Session) -> None:
        def job():
            opened = open_session(session)
            # Qt runs threads of its own: start worker processes fresh, never by fork.
            result = process_session(opened, progress=self.progressed.emit, stop=self._stop, start_method="spawn")
            return result, write_outputs(result, session, session.folder / "out")

        self.guarded(job, lambda done: self.finished.emit(*done), self.cancelled.emit)
