"""Estimates the camera offsets from the footage (`chromocap sync`) off the GUI thread, with progress and Cancel."""

from __future__ import annotations

from PySide6.QtCore import Signal, Slot

from chromocap.session.session import Session
from chromocap.session.sync import estimate_offsets
from chromocap.workers.cancellable import CancellableWorker


class SyncWorker(CancellableWorker):
    """Emits `progressed`, then `finished(offsets tuple, SyncEstimate)`, `cancelled()` or `errored(message)`.
    Writes nothing: the window decides whether to keep the offsets."""

    finished = Signal(object, object)
    cancelled = Signal()

    @Slot(object)
    def run(self, session: Session) -> None:
        self.guarded(lambda: estimate_offsets(session, progress=self.progressed.emit, stop=self._stop),
                     lambda done: self.finished.emit(*done), self.cancelled.emit)
