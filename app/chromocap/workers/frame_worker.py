"""Analyses the frame the operator is looking at, off the GUI thread; latest request wins."""

from __future__ import annotations

import logging
import threading

from PySide6.QtCore import QObject, Qt, QThread, Signal, Slot

from chromocap.core.camera import Camera
from chromocap.errors import ChromocapError
from chromocap.session.preview import PreviewRequest
from chromocap.session.preview_process import PreviewProcess
from chromocap.session.processing import ProcessResult
from chromocap.session.session import Session
from chromocap.workers.cancellable import unexpected

log = logging.getLogger(__name__)


class FrameWorker(QObject):
    """Lives on its own thread; `request` may be called from any thread.

    Requests are coalesced: while one frame is being analysed, newer requests
    replace each other, so only the latest is worked on next and the queue
    never grows. Emits `frame_analysed(FramePreview)` or `errored(str)`.
    """

    frame_analysed = Signal(object)
    errored = Signal(str)
    _wake = Signal()

    def __init__(self) -> None:
        super().__init__()
        self._lock = threading.Lock()
        self._pending: PreviewRequest | None = None
        self._result: ProcessResult | None = None
        self._previewer = PreviewProcess()  # analyses frames in a process of its own, one ahead
        self._open = False
        self._wake.connect(self._run, Qt.ConnectionType.QueuedConnection)

    def request(self, request: PreviewRequest) -> None:
        """Ask for a frame; replaces any request not yet started."""
        with self._lock:
            self._pending = request
        # Always wake: a wake queued earlier may run before a session or result
        # sent since, and must not take this request with it.
        self._wake.emit()

    @Slot(object, object)
    def open_session(self, session: Session, cameras: list[Camera]) -> None:
        """Switch to another session (call through a queued connection)."""
        self._open = False
        try:
            self._previewer.open(session, cameras)
            self._open = True
        except ChromocapError as exc:
            self.errored.emit(str(exc))
        except Exception as exc:  # noqa: BLE001 (the worker boundary: the window must hear of any failure)
            self.errored.emit(unexpected(exc))

    def set_result(self, result: ProcessResult | None) -> None:
        """Label from this processed take from the next request on (call from any thread).

        Not a queued slot: a request made right after must see the result, and
        a queued call could arrive after the wake that takes that request.
        """
        with self._lock:
            self._result = result

    @Slot()
    def close(self) -> None:
        """Stop the preview process (a later session starts it again)."""
        self._open = False
        self._previewer.close()

    @Slot()
    def _run(self) -> None:
        with self._lock:
            request, self._pending = self._pending, None
            result = self._result
        if request is None or not self._open:
            return
        try:
            self._previewer.set_result(result)
            preview = self._previewer.analyse(request)
        except ChromocapError as exc:
            self.errored.emit(str(exc))
            return
        except Exception as exc:  # noqa: BLE001 (the worker boundary: the window must hear of any failure)
            self.errored.emit(unexpected(exc))
            return
        self.frame_analysed.emit(preview)


class WorkerThread:
    """A parentless worker QObject moved to its own QThread, stopped and joined on demand."""

    def __init__(self, worker: QObject, name: str) -> None:
        self.worker = worker
        self.thread = QThread()
        self.thread.setObjectName(name)
        worker.moveToThread(self.thread)
        self.thread.start()

    def stop(self, timeout_ms: int = 5000) -> None:
        self.thread.quit()
        if not self.thread.wait(timeout_ms):
            log.warning("worker thread %s did not stop in time", self.thread.objectName())
