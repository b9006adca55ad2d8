"""Processes a whole session off the GUI thread, with progress and Cancel."""

from __future__ import annotations

from PySide6.QtCore import Signal, Slot

from chromocap.errors import ChromocapError
from chromocap.session.processing import Cancelled, open_session, process_session
from chromocap.session.results import write_outputs
from chromocap.session.session import Session
from chromocap.workers.cancellable import CancellableWorker, unexpected


class ProcessWorker(CancellableWorker):
    """Processes a session and writes its outputs into SESSION/out.

    Emits `progressed(done, total)`, then one of `finished(ProcessResult,
    written paths)`, `cancelled()` or `errored(message)`.
    """

    finished = Signal(object, object)
    cancelled = Signal()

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
        except Exception as exc:  # noqa: BLE001 (the worker boundary: the window must hear of any failure)
            self.errored.emit(unexpected(exc))
        else:
            self.finished.emit(result, written)
