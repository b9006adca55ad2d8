"""Capture mode: record a take from live cameras, watching each feed with its blobs, fps and dropped frames."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
from PySide6.QtCore import Qt, QTimer, Signal
from PySide6.QtGui import QImage, QPixmap
from PySide6.QtWidgets import (
    QDialog,
    QDoubleSpinBox,
    QFileDialog,
    QFormLayout,
    QGridLayout,
    QHBoxLayout,
    QLabel,
    QLineEdit,
    QPlainTextEdit,
    QProgressBar,
    QPushButton,
    QVBoxLayout,
    QWidget,
)

from chromocap.core.skeleton import COLOUR_BGR, COLOURS
from chromocap.errors import UsageError
from chromocap.session.capture import (
    CameraStatus,
    CapturePreview,
    CaptureReport,
    CaptureRequest,
    Recorder,
    parse_size,
)
from chromocap.workers.capture_worker import CaptureWorker
from chromocap.workers.frame_worker import WorkerThread

PANE_WIDTH = 320
POLL_MS = 100
DEFAULT_SOURCES = "sim:1\nsim:2\nsim:3"


class LivePane(QWidget):
    """One camera's feed with its blobs drawn on, and a line of status under it."""

    def __init__(self, name: str, source: str) -> None:
        super().__init__()
        self.title = QLabel(f"<b>{name}</b> — {source}")
        self.image = QLabel("waiting for the first frame…")
        self.image.setAlignment(Qt.AlignmentFlag.AlignCenter)
        self.image.setMinimumSize(PANE_WIDTH, PANE_WIDTH * 3 // 4)
        self.image.setStyleSheet("background: black; color: #aaa")
        self.state = QLabel("")
        layout = QVBoxLayout(self)
        layout.setContentsMargins(0, 0, 0, 0)
        for widget in (self.title, self.image, self.state):
            layout.addWidget(widget)

    def show_preview(self, preview: CapturePreview) -> None:
        if preview.frame is None:
            return
        frame = preview.frame
        scale = PANE_WIDTH / frame.shape[1]
        small = cv2.resize(frame, (PANE_WIDTH, int(round(frame.shape[0] * scale))), interpolation=cv2.INTER_AREA)
        if preview.blobs is not None:
            for centre, radius, colour in zip(preview.blobs.centres * scale, preview.blobs.radii * scale,
                                              preview.blobs.colours, strict=True):
                bgr = tuple(int(v) for v in COLOUR_BGR[COLOURS[int(colour) - 1]])
                cv2.circle(small, (int(centre[0]), int(centre[1])), max(int(radius) + 3, 4), bgr, 1, cv2.LINE_AA)
        rgb = np.ascontiguousarray(small[..., ::-1])
        image = QImage(rgb.data, rgb.shape[1], rgb.shape[0], rgb.strides[0], QImage.Format.Format_RGB888)
        self.image.setPixmap(QPixmap.fromImage(image.copy()))

    def show_status(self, status: CameraStatus, died: bool) -> None:
        if died:
            text = f"<span style='color:#e33'><b>STOPPED delivering at {status.stopped_s:.1f} s</b></span>"
        else:
            text = f"{status.fps:4.1f} fps"
        text += f" · {status.written} frames · {status.dropped} dropped"
        if status.problem:
            text += f" · {status.problem}"
        self.state.setText(text)


class CaptureDialog(QDialog):
    """Record a take: the sources, then Record / Stop. `captured(folder)` once the session is written."""

    captured = Signal(str)
    _open_in_worker = Signal(object)
    _finish_in_worker = Signal(object)

    def __init__(self, parent: QWidget | None = None, start_folder: Path | None = None) -> None:
        super().__init__(parent)
        self.setWindowTitle("Capture from live cameras")
        self.recorder: Recorder | None = None
        self._closing: Recorder | None = None  # a take whose files are being closed in the worker
        self.report: CaptureReport | None = None
        self.panes: list[LivePane] = []
        self.folder = QLineEdit(str((start_folder or Path.home()) / "take1"))
        browse = QPushButton("Browse…")
        browse.clicked.connect(self._choose_folder)
        folder_row = QHBoxLayout()
        folder_row.addWidget(self.folder, 1)
        folder_row.addWidget(browse)
        self.sources = QPlainTextEdit(DEFAULT_SOURCES)
        self.sources.setToolTip("one camera per line: a device index (0), /dev/videoN, a stream URL, a video file, "
                                "or sim:N[?drop=P&die=S&jitter=MS&start=S] (the simulated demo rig)")
        self.sources.setMaximumHeight(80)
        self.fps = QDoubleSpinBox()
        self.fps.setRange(1, 240)
        self.fps.setValue(30)
        self.fps.setSuffix(" fps")
        self.size = QLineEdit()
        self.size.setPlaceholderText("as the camera gives (or e.g. 1280x720)")
        self.calibration = QLineEdit()
        self.calibration.setPlaceholderText("calibration.toml of this rig (the demo rig's for sim: cameras)")
        self.seconds = QDoubleSpinBox()
        self.seconds.setRange(0, 36000)
        self.seconds.setSpecialValueText("until Stop")
        self.seconds.setSuffix(" s")
        form = QFormLayout()
        form.addRow("New session folder", folder_row)
        form.addRow("Cameras", self.sources)
        form.addRow("Frame rate", self.fps)
        form.addRow("Frame size", self.size)
        form.addRow("Calibration", self.calibration)
        form.addRow("Stop after", self.seconds)

        self.record = QPushButton("Record")
        self.record.setDefault(True)
        self.record.clicked.connect(self._record_or_stop)
        self.close_button = QPushButton("Close")
        self.close_button.clicked.connect(self.reject)
        self.progress = QProgressBar()
        self.progress.hide()
        self.state = QLabel("Set the cameras, then Record.")
        self.state.setWordWrap(True)
        buttons = QHBoxLayout()
        buttons.addWidget(self.state, 1)
        buttons.addWidget(self.progress)
        buttons.addWidget(self.record)
        buttons.addWidget(self.close_button)
        self.pane_grid = QGridLayout()
        layout = QVBoxLayout(self)
        layout.addLayout(form)
        layout.addLayout(self.pane_grid, 1)
        layout.addLayout(buttons)

        self.worker = CaptureWorker()
        self.thread = WorkerThread(self.worker, "capture-worker")
        self.worker.progressed.connect(self._on_progress)
        self.worker.recording.connect(self._on_recording)
        self.worker.finished.connect(self._on_finished)
        self.worker.errored.connect(self._on_error)
        self._open_in_worker.connect(self.worker.open_cameras)
        self._finish_in_worker.connect(self.worker.finish)
        self.timer = QTimer(self)
        self.timer.setInterval(POLL_MS)
        self.timer.timeout.connect(self._poll)
        self.finished.connect(self._shutdown)
        self.resize(3 * PANE_WIDTH + 60, 700)

    def _choose_folder(self) -> None:
        folder = QFileDialog.getExistingDirectory(self, "Folder for the new session", self.folder.text())
        if folder:
            self.folder.setText(folder)

    def request(self) -> CaptureRequest:
        """The take as set in the form; UsageError for a value that cannot work."""
        sources = tuple(line.strip() for line in self.sources.toPlainText().splitlines() if line.strip())
        if not sources:
            raise UsageError("add at least one camera: a device index, /dev/videoN, a URL, a video file or sim:N")
        if not self.folder.text().strip():
            raise UsageError("choose a folder for the new session")
        size = parse_size(self.size.text(), "frame size")
        calibration = Path(self.calibration.text().strip()) if self.calibration.text().strip() else None
        return CaptureRequest(Path(self.folder.text().strip()), sources, self.fps.value(), size, calibration)

    def _record_or_stop(self) -> None:
        if self.recorder is not None:
            self.stop("stopped with Stop")
            return
        try:
            request = self.request()
        except UsageError as exc:
            self.state.setText(str(exc))
            return
        self._make_panes(request.sources)
        self.record.setEnabled(False)
        self.progress.setRange(0, 0)
        self.progress.show()
        self.state.setText("opening the cameras (the simulated ones are rendered on first use)…")
        self.worker.reset()
        self._open_in_worker.emit(request)

    def _make_panes(self, sources: tuple[str, ...]) -> None:
        for pane in self.panes:
            pane.setParent(None)
            pane.deleteLater()
        self.panes = [LivePane(f"cam{i + 1}", s) for i, s in enumerate(sources)]
        for i, pane in enumerate(self.panes):
            self.pane_grid.addWidget(pane, 0, i)

    def _on_progress(self, done: int, total: int) -> None:
        self.progress.setRange(0, max(total, 1))
        self.progress.setValue(done)

    def _on_recording(self, recorder: Recorder) -> None:
        self.recorder = recorder
        self.progress.hide()
        self.record.setText("Stop")
        self.record.setEnabled(True)
        self.close_button.setEnabled(False)
        self.state.setText(f"recording into {recorder.folder}")
        self.timer.start()

    def _poll(self) -> None:
        recorder = self.recorder
        if recorder is None:
            return
        for pane, preview, status in zip(self.panes, recorder.previews(), recorder.status(), strict=True):
            pane.show_preview(preview)
            pane.show_status(status, recorder.died(status))
        seconds = self.seconds.value()
        elapsed = recorder.clock.now()
        self.state.setText(f"recording into {recorder.folder}: {elapsed:.1f} s")
        if recorder.stopped:
            self.stop("")
        elif seconds and elapsed >= seconds:
            self.stop(f"{seconds:g} s recorded")
        elif not recorder.delivering:
            self.stop("every camera has stopped delivering")

    def stop(self, reason: str) -> None:
        """End the take: every file is closed and the session written in the background."""
        recorder = self.recorder
        if recorder is None:
            return
        self.recorder = None
        self.timer.stop()
        if reason:
            recorder.stop(reason)
        self.record.setEnabled(False)
        self.state.setText("closing the files and writing the session…")
        self._closing = recorder
        self._finish_in_worker.emit(recorder)

    def _on_finished(self, report: CaptureReport) -> None:
        self._closing = None
        self.report = report
        self.record.setText("Record")
        self.record.setEnabled(True)
        self.close_button.setEnabled(True)
        self.state.setText("\n".join(report.lines))
        self.captured.emit(str(report.session.folder))

    def _on_error(self, message: str) -> None:
        self.recorder = self._closing = None
        self.timer.stop()
        self.progress.hide()
        self.record.setText("Record")
        self.record.setEnabled(True)
        self.close_button.setEnabled(True)
        self.state.setText(message)

    def _shutdown(self) -> None:
        """The dialog is closing: a take still running or closing is finished here, so no file is left open."""
        for recorder in (self.recorder, self._closing):
            if recorder is not None:
                recorder.stop("the capture window was closed")
                recorder.finish()
        self.recorder = self._closing = None
        self.worker.cancel()
        self.thread.stop()
