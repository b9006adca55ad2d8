"""Calibrates the rig (or refines it from the take) off the GUI thread, with progress and Cancel."""

from __future__ import annotations

from PySide6.QtCore import Signal, Slot

from chromocap.session.calibrate import CalibrationReport, calibrate_session, refine_session, write_calibration
from chromocap.session.processing import Cancelled
from chromocap.session.session import Session
from chromocap.workers.cancellable import CancellableWorker


class CalibrateWorker(CancellableWorker):
    """Runs `chromocap calibrate` steps, or `calibrate refine` (steps == ("refine",)), and writes
    calibration.toml. Emits `progressed`, then `finished(report lines)`, `cancelled()` or `errored(message)`."""

    finished = Signal(object)
    cancelled = Signal()

    def _progress(self, done: int, total: int) -> None:
        if self._stop.is_set():
            raise Cancelled("calibration cancelled")
        self.progressed.emit(done, total)

    @Slot(object, object)
    def run(self, session: Session, steps: tuple[str, ...] | None) -> None:
        def job() -> list[str]:
            if steps == ("refine",):
                cameras, lines, metadata = refine_session(session, progress=self._progress)
                report = CalibrationReport(lines=lines, metadata=metadata)
            else:
                cameras, report = calibrate_session(session, steps, progress=self._progress)
            if self._stop.is_set():
                raise Cancelled("calibration cancelled")
            backup = write_calibration(session, cameras, report)
            kept = f" (previous file kept as {backup.name})" if backup else ""
            return [*report.lines, f"wrote {session.calibration_path}{kept}"]

        self.guarded(job, self.finished.emit, self.cancelled.emit)
