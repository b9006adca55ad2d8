"""Opens the live cameras and ends the take off the GUI thread (the simulated cameras render on first use)."""

from __future__ import annotations

from PySide6.QtCore import Signal, Slot

from chromocap.session.capture import CaptureReport, CaptureRequest, Recorder
from chromocap.workers.cancellable import CancellableWorker


class CaptureWorker(CancellableWorker):
    """`open_cameras` emits `progressed` while preparing, then `recording(Recorder)` once every camera
    runs, or `errored(message)` (nothing written). `finish(recorder)` closes every file, writes the
    session and emits `finished(CaptureReport)`. The recorder's own threads do the recording."""

    recording = Signal(object)
    finished = Signal(object)

    @Slot(object)
    def open_cameras(self, request: CaptureRequest) -> None:
        def job() -> Recorder:
            recorder = Recorder(request.folder, request.sources, request.fps, request.size, request.calibration,
                                progress=self.progressed.emit)
            recorder.start()
            return recorder

        self.guarded(job, self.recording.emit)

    @Slot(object)
    def finish(self, recorder: Recorder) -> None:
        def job() -> CaptureReport:
            return recorder.finish()

        self.guarded(job, self.finished.emit)
