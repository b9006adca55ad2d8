"""Calibrates the rig (or refines it from the take) off the GUI thread, with progress and Cancel."""

from __future__ import annotations

from PySide6.QtCore import Signal, Slot

from chromocap.errors import ChromocapError
from chromocap.session.calibrate import CalibrationReport, calibrate_session, refine_session, write_calibration
from chromocap.session.processing import Cancelled
from chromocap.session.session import Session
from chromocap.workers.cancellable import CancellableWorker, unexpected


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
        try:
            if steps == ("refine",):
                cameras, lines, metadata = refine_session(session, progress=self._progress)
                report = CalibrationReport(lines=lines, metadata=metadata)
            else:
                cameras, report = calibrate_session(session, steps, progress=self._progress)
            if self._stop.is_set():
                raise Cancelled("calibration cancelled")
            backup = write_calibration(session, cameras, report)
        except Cancelled:
            self.cancelled.emit()
        except ChromocapError as exc:
            self.errored.emit(str(exc))
        except Exception as exc:  # noqa: BLE001 (the worker boundary: the window must hear of any failure)
            self.errored.emit(unexpected(exc))
        else:
            kept = f" (previous file kept as {backup.name})" if backup else ""
            self.finished.emit([*report.lines, f"wrote {session.calibration_path}{kept}"])
