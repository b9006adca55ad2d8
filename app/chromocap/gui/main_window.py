"""The main window: three synced video panes, skeleton views, timeline, processing and export."""

from __future__ import annotations

import logging
from pathlib import Path

import pyqtgraph as pg
from PySide6.QtCore import QSettings, Qt, Signal
from PySide6.QtGui import QAction, QKeySequence, QShortcut
from PySide6.QtWidgets import (
    QAbstractSlider,
    QApplication,
    QDockWidget,
    QFileDialog,
    QHBoxLayout,
    QLabel,
    QMainWindow,
    QMessageBox,
    QProgressBar,
    QPushButton,
    QSplitter,
    QTabWidget,
    QVBoxLayout,
    QWidget,
)

from chromocap.core.skeleton import COLOURS, JOINTS
from chromocap.errors import ChromocapError
from chromocap.gui.calibrate_panel import CalibratePanel
from chromocap.gui.detection_panel import DetectionPanel
from chromocap.gui.session_model import SessionModel
from chromocap.gui.skeleton_view import SkeletonViews
from chromocap.gui.timeline import Timeline
from chromocap.gui.trajectory_panel import TrajectoryPanel
from chromocap.gui.video_pane import VideoPane
from chromocap.session.exchange import ExportOptions, motion_from_track, write_motion
from chromocap.session.preview import FramePreview, PreviewRequest
from chromocap.session.processing import OpenedSession, ProcessResult, open_session
from chromocap.session.results import load_outputs
from chromocap.session.session import load_session
from chromocap.session.sync import estimate_lines, unsure_cameras
from chromocap.workers.calibrate_worker import CalibrateWorker
from chromocap.workers.demo_worker import DemoWorker
from chromocap.workers.frame_worker import FrameWorker, WorkerThread
from chromocap.workers.process_worker import ProcessWorker
from chromocap.workers.sync_worker import SyncWorker

log = logging.getLogger(__name__)

# Before any pyqtgraph item exists: images are (rows, columns) like numpy and OpenCV.
pg.setConfigOptions(imageAxisOrder="row-major", antialias=True)

RECENT_KEY = "recent_sessions"
DOCK_WIDTH = 300
MAX_RECENT = 8
EXPORT_FORMATS = {
    "CSM — Character Studio markers along the actor's own axes (*.csm)": (".csm", ExportOptions()),
    "CSM — Character Studio markers along the world axes, as in the thesis (*.csm)": (
        ".csm", ExportOptions(derivation="paper")),
    "C3D — the twelve joints, with reprojection residuals (*.c3d)": (".c3d", ExportOptions()),
    "C3D — the thirty CSM markers (*.c3d)": (".c3d", ExportOptions(markers="csm")),
    "TRC — the twelve joints for OpenSim, Y up (*.trc)": (".trc", ExportOptions(y_up=True)),
    "TRC — the twelve joints, Z up as in Chromocap (*.trc)": (".trc", ExportOptions()),
    "BVH — a skeleton for Blender, in metres (*.bvh)": (".bvh", ExportOptions(bvh_unit="m")),
    "BVH — a skeleton for MotionBuilder, Maya and 3ds Max, in centimetres (*.bvh)": (
        ".bvh", ExportOptions(bvh_unit="cm")),
    "joints.csv — the twelve joints as Chromocap writes them (*.csv)": (".csv", ExportOptions()),
}
"""Save-dialog filter -> (extension, how to write it)."""


class MainWindow(QMainWindow):
    """The review application's window. `frame_shown(FramePreview)` after every repaint."""

    frame_shown = Signal(object)
    processing_done = Signal(object)  # ProcessResult, or None when cancelled or failed
    unexpected_error = Signal(str)  # from any thread; shown as a dialog on the GUI thread
    _open_in_worker = Signal(object, object)
    _process_in_worker = Signal(object)
    _calibrate_in_worker = Signal(object, object)
    calibration_done = Signal(object)  # report lines, or None when cancelled or failed
    _render_demo = Signal(str, int)
    _sync_in_worker = Signal(object)
    sync_done = Signal(object)  # the offsets found, or None when cancelled or failed

    def __init__(self, settings: QSettings | None = None) -> None:
        super().__init__()
        self.setWindowTitle("Chromocap")
        self.settings = settings or QSettings()
        self.model = SessionModel()
        self.panes: list[VideoPane] = []
        self.dialogs: list[QMessageBox] = []
        self.last_message = ""
        self._request_id = 0
        self._shown_id = -1
        self._preview: FramePreview | None = None

        self.frame_worker = FrameWorker()
        self.frame_thread = WorkerThread(self.frame_worker, "frame-worker")
        self.frame_worker.frame_analysed.connect(self._on_frame_analysed)
        self.frame_worker.errored.connect(self.show_error)
        self._open_in_worker.connect(self.frame_worker.open_session)
        self.process_worker, self.process_thread = self._start_worker(
            ProcessWorker(), "process-worker", self._process_in_worker, self._on_progress, self._on_processed,
            self._on_process_cancelled, self._on_process_failed)
        self.calibrate_worker, self.calibrate_thread = self._start_worker(
            CalibrateWorker(), "calibrate-worker", self._calibrate_in_worker, self._on_calibrate_progress,
            self._on_calibrated, self._on_calibrate_cancelled, self._on_calibrate_failed)
        self.sync_worker, self.sync_thread = self._start_worker(
            SyncWorker(), "sync-worker", self._sync_in_worker, self._on_progress, self._on_synced,
            self._on_sync_cancelled, self._on_sync_failed)
        self.question: QMessageBox | None = None  # the latest yes/no question, kept for tests

        self.unexpected_error.connect(self._on_unexpected_error)
        self._build_ui()
        self.model.frame_changed.connect(self._request_preview)
        self.model.offsets_changed.connect(self._on_offsets)
        self.model.detection_changed.connect(self._request_preview)
        self.model.dirty_changed.connect(self._on_dirty)
        self.model.result_changed.connect(self._on_result)
        self.detection_panel.options_changed.connect(self._on_options)
        self._restore_layout()
        self._stopped = False
        app = QApplication.instance()
        if app is not None:
            app.aboutToQuit.connect(self.shutdown)

    @staticmethod
    def _start_worker(worker, name: str, request: Signal, progressed, finished, cancelled, failed):
        """Move a cancellable worker to its own thread, wired to the window's handlers; `request` runs its job."""
        thread = WorkerThread(worker, name)
        worker.progressed.connect(progressed)
        worker.finished.connect(finished)
        worker.cancelled.connect(cancelled)
        worker.errored.connect(failed)
        request.connect(worker.run)
        return worker, thread

    # ----- building -------------------------------------------------------------------------

    def _build_ui(self) -> None:
        self.panes_box = QWidget()
        self.panes_layout = QHBoxLayout(self.panes_box)
        self.panes_layout.setContentsMargins(0, 0, 0, 0)
        self.skeleton = SkeletonViews()
        self.trajectory = TrajectoryPanel(self.model)
        self.lower_tabs = QTabWidget()
        self.lower_tabs.addTab(self.skeleton, "Skeleton")
        self.lower_tabs.addTab(self.trajectory, "Trajectory and corrections")
        splitter = QSplitter(Qt.Orientation.Vertical)
        splitter.setObjectName("main-splitter")
        splitter.addWidget(self.panes_box)
        splitter.addWidget(self.lower_tabs)
        splitter.setStretchFactor(0, 3)
        splitter.setStretchFactor(1, 2)
        self.splitter = splitter
        self.timeline = Timeline(self.model)
        self.sync_button = QPushButton("Sync here")
        self.sync_button.setToolTip("the panes show the same instant now: keep these offsets (saved to session.toml)")
        self.sync_button.clicked.connect(self.sync_here)
        self.auto_sync_button = QPushButton("Auto-sync")
        self.auto_sync_button.setToolTip("find the offsets from the footage: the views of the balls agree best when "
                                         "the recordings are lined up")
        bottom = QHBoxLayout()
        bottom.addWidget(self.timeline, 1)
        bottom.addWidget(self.sync_button)
        bottom.addWidget(self.auto_sync_button)
        central = QWidget()
        column = QVBoxLayout(central)
        column.setContentsMargins(4, 4, 4, 4)
        column.addWidget(splitter, 1)
        column.addLayout(bottom)
        self.setCentralWidget(central)

        self.detection_panel = DetectionPanel(self.model)
        dock = QDockWidget("Detection", self)
        self.detection_dock = dock
        dock.setObjectName("detection-dock")
        dock.setWidget(self.detection_panel)
        self.addDockWidget(Qt.DockWidgetArea.RightDockWidgetArea, dock)
        self.calibrate_panel = CalibratePanel()
        calibrate_dock = QDockWidget("Calibrate", self)
        calibrate_dock.setObjectName("calibrate-dock")
        calibrate_dock.setWidget(self.calibrate_panel)
        self.addDockWidget(Qt.DockWidgetArea.RightDockWidgetArea, calibrate_dock)
        self.tabifyDockWidget(dock, calibrate_dock)
        dock.raise_()
        self.calibrate_panel.requested.connect(self.start_calibration)
        # Direct: the worker's own thread is busy calibrating and would never see a queued call.
        self.calibrate_panel.cancel_requested.connect(self.calibrate_worker.cancel, Qt.ConnectionType.DirectConnection)


        self.progress = QProgressBar()
        self.progress.setMaximumWidth(260)
        self.progress.hide()
        self.status_label = QLabel("")
        self.statusBar().addWidget(self.status_label, 1)
        self.statusBar().addPermanentWidget(self.progress)

        def action(text: str, slot, shortcut: str | None = None, tip: str = "") -> QAction:
            a = QAction(text, self)
            a.triggered.connect(slot)
            if shortcut:
                a.setShortcut(QKeySequence(shortcut))
            a.setToolTip(tip or text)
            return a

        self.new_action = action("New…", self.new_session, "Ctrl+N", "new session from videos")
        self.open_action = action("Open…", self.choose_session, "Ctrl+O", "open a session folder")
        self.capture_action = action("Capture…", self.capture, "Ctrl+R",
                                     "record a take from live cameras into a new session")
        self.save_action = action("Save", self.save_session, "Ctrl+S", "save offsets and detection settings")
        self.process_action = action("Process", self.start_processing, "Ctrl+P",
                                     "detect, label and triangulate every frame")
        self.auto_sync_action = action("Auto-sync", self.start_auto_sync, "Ctrl+Shift+A",
                                       "find the camera offsets from the footage")
        self.auto_sync_button.clicked.connect(self.auto_sync_action.trigger)
        self.cancel_action = action("Cancel", self.cancel_processing, None, "stop processing or auto-sync")
        self.export_action = action("Export…", self.export, "Ctrl+E", "export the processed take")
        self.quit_action = action("Quit", self.close, "Ctrl+Q")
        self.cancel_action.setEnabled(False)
        self.file_menu = self.menuBar().addMenu("&File")
        file_menu = self.file_menu
        for a in (self.new_action, self.open_action, self.capture_action, self.save_action):
            file_menu.addAction(a)
        self.recent = file_menu.addMenu("Open recent")
        file_menu.addSeparator()
        file_menu.addAction(self.export_action)
        file_menu.addSeparator()
        file_menu.addAction(self.quit_action)
        process_menu = self.process_menu = self.menuBar().addMenu("&Process")
        process_menu.addAction(self.process_action)
        process_menu.addAction(self.auto_sync_action)
        process_menu.addAction(self.cancel_action)
        self.view_3d_action = action("3D skeleton window", self._toggle_3d, "Ctrl+3",
                                     "the skeleton in 3D, in a window of its own (needs OpenGL)")
        self.view_3d_action.setCheckable(True)
        self.view_menu = self.menuBar().addMenu("&View")
        self.view_menu.addAction(self.view_3d_action)
        self.skeleton.closed_3d.connect(lambda: self.view_3d_action.setChecked(False))  # closed by its title bar
        toolbar = self.addToolBar("Main")
        toolbar.setObjectName("main-toolbar")
        self.toolbar = toolbar
        for a in (self.open_action, self.save_action, self.process_action, self.cancel_action, self.export_action):
            toolbar.addAction(a)
        self._update_recent_menu()

        self.shortcuts = {}
        for key, slot in (
            ("Space", self.timeline.toggle_play),
            ("Left", lambda: self._step(-1)),
            ("Right", lambda: self._step(1)),
            ("Home", self.timeline.go_first),
            ("End", self.timeline.go_last),
        ):
            self.shortcuts[key] = QShortcut(QKeySequence(key), self, activated=slot,
                                            context=Qt.ShortcutContext.WindowShortcut)
        self._enable_session_actions(False)

    def _step(self, frames: int) -> None:
        """Left/Right: step the slider that has the focus (a pane's own scrub), else the timeline."""
        focused = QApplication.focusWidget()
        if isinstance(focused, QAbstractSlider) and focused is not self.timeline.slider:
            focused.setValue(focused.value() + frames * focused.singleStep())
        else:
            self.timeline.step(frames)

    def _enable_session_actions(self, enabled: bool) -> None:
        for a in (self.save_action, self.process_action, self.export_action, self.auto_sync_action):
            a.setEnabled(enabled)
        self.sync_button.setEnabled(enabled)
        self.auto_sync_button.setEnabled(enabled)
        self.calibrate_panel.set_enabled(enabled)

    def _make_panes(self, opened: OpenedSession) -> None:
        for pane in self.panes:
            pane.setParent(None)
            pane.deleteLater()
        self.panes = []
        for i, entry in enumerate(opened.session.cameras):
            pane = VideoPane(i, entry.name)
            pane.set_video(opened.frame_counts[i], opened.cameras[i].size)
            pane.offset_edited.connect(self.model.set_offset)
            self.panes_layout.addWidget(pane)
            self.panes.append(pane)

    # ----- sessions -------------------------------------------------------------------------

    def open_session(self, location: str | Path) -> bool:
        """Open a session folder (or its session.toml); a problem is shown as a dialog."""
        try:
            session = load_session(location)
            opened = open_session(session)
        except ChromocapError as exc:
            self.show_error(str(exc), "Cannot open the session")
            return False
        self._make_panes(opened)
        self.skeleton.set_colours([COLOURS.index(session.markers[j]) + 1 for j in JOINTS])
        self.skeleton.set_cameras(opened.cameras)
        self.calibrate_panel.footage.set_session(session)
        self.frame_worker.set_result(None)
        self._open_in_worker.emit(session, opened.cameras)
        self.model.load(session, opened.cameras, opened.frame_counts)
        self._remember_recent(session.folder)
        self._enable_session_actions(True)
        self.setWindowTitle(f"Chromocap — {session.name}")
        status = f"opened {session.folder}"
        try:
            earlier = load_outputs(session, opened.frame_counts)
        except ChromocapError as exc:
            earlier = None
            status += f"; its earlier take was not loaded ({exc})"
        if earlier is not None:
            self.model.set_result(earlier)
            status += f"; showing the take processed earlier ({earlier.summary()})"
        self.status(status)
        if opened.warnings:
            self.show_warning("\n\n".join(opened.warnings), "Problems with the recordings")
        return True

    def start_demo(self, folder: Path, frames: int) -> WorkerThread:
        """Render the demo session into `folder` in the background, then open it.

        Returns the worker's thread (stop it when the application ends).
        """
        self.status("rendering the demo session (first start only)…")
        self.progress.setRange(0, 0)
        self.progress.show()
        worker = DemoWorker()
        thread = WorkerThread(worker, "demo-worker")
        # Bound methods of the window: Qt then runs them on the GUI thread.
        worker.progressed.connect(self._on_progress)
        worker.finished.connect(self.open_rendered_demo)
        worker.errored.connect(self.show_error)
        # Direct: the worker's own thread is busy rendering and would never see a queued call.
        QApplication.instance().aboutToQuit.connect(worker.cancel, Qt.ConnectionType.DirectConnection)
        self._render_demo.connect(worker.render)
        self._render_demo.emit(str(folder), int(frames))
        self._demo = (worker, thread)
        return thread

    def open_rendered_demo(self, folder: str) -> None:
        """The demo session has been rendered in the background: show it."""
        self.progress.hide()
        self.open_session(folder)

    def choose_session(self) -> None:
        folder = QFileDialog.getExistingDirectory(self, "Open a session folder", str(self.model.folder or Path.home()))
        if folder:
            self.open_session(folder)

    def new_session(self) -> None:
        from chromocap.gui.new_session import NewSessionDialog

        dialog = NewSessionDialog(self)
        dialog.created.connect(self._open_new_session)
        dialog.open()

    def capture(self) -> None:
        """Capture mode: record from live cameras; the new session opens here for review."""
        from chromocap.gui.capture_dialog import CaptureDialog

        start = self.model.folder.parent if self.model.folder is not None else Path.home()
        self.capture_dialog = CaptureDialog(self, start)
        self.capture_dialog.captured.connect(self._open_captured)
        self.capture_dialog.open()

    def _open_captured(self, folder: str) -> None:
        report = self.capture_dialog.report
        self.capture_dialog.accept()
        if self.open_session(folder) and report is not None:
            self.status(f"captured {folder}: {report.stop_reason}")
            if any("STOPPED" in line or "left out" in line for line in report.lines):
                self.show_warning("\n".join(report.lines), "A camera stopped during the take")

    def _open_new_session(self, folder: str) -> None:
        """A session made from recordings started separately: open it and offer to line them up."""
        if not self.open_session(folder) or len(self.model.offsets) < 2:
            return
        self._ask("Line up the recordings?",
                  "These recordings were started separately. Find their offsets from the footage now (Auto-sync)? "
                  "You can fine-tune them with the pane sliders and Sync here afterwards.",
                  "Auto-sync", self.auto_sync_action.trigger, "Not now")

    def save_session(self, backup: bool = False) -> bool:
        """Write session.toml (keeping the previous file as .bak with `backup`); False on failure."""
        try:
            kept = self.model.save(backup=backup)
        except ChromocapError as exc:
            self.show_error(str(exc), "Cannot save the session")
            return False
        self.status(f"saved {self.model.session.path}" + (f" (previous file kept as {kept.name})" if kept else ""))
        return True

    def sync_here(self) -> None:
        """The operator has brought every pane to the same instant: keep these offsets."""
        if self.model.session is None:
            return
        try:
            backup = self.model.save(backup=True)
        except ChromocapError as exc:
            self.show_error(str(exc), "Cannot save the offsets")
            return
        offsets = ", ".join(str(o) for o in self.model.offsets)
        kept = f" (previous file kept as {backup.name})" if backup else ""
        self.status(f"synced: offsets {offsets} saved to session.toml{kept}")

    def start_auto_sync(self) -> None:
        """Estimate the offsets from the footage in the background (as `chromocap sync`)."""
        if self.model.session is None or self.cancel_action.isEnabled():
            return
        self._set_busy(True)
        self.status("auto-sync: naming each camera's balls and matching the cameras…")
        self.sync_worker.reset()
        self._sync_in_worker.emit(self.model.edited_session())

    def _set_busy(self, busy: bool) -> None:
        """Processing or auto-sync is running: one at a time, with Cancel."""
        for a in (self.process_action, self.auto_sync_action):
            a.setEnabled(not busy)
        self.auto_sync_button.setEnabled(not busy)
        self.cancel_action.setEnabled(busy)
        self.progress.setRange(0, 0)
        self.progress.setVisible(busy)

    def _on_synced(self, offsets: tuple[int, ...], estimate) -> None:
        self._set_busy(False)
        session = self.model.edited_session()
        lines = estimate_lines(session, offsets, estimate)
        unsure = unsure_cameras(session, estimate)
        if not unsure:
            self._keep_synced(offsets, lines)
            self.sync_done.emit(offsets)
            return
        self.status(f"auto-sync: not sure of {', '.join(unsure)}; the offsets were left as they were")
        self._ask("Auto-sync is not sure",
                  f"Not sure of {', '.join(unsure)}: another offset fits the footage almost as well, or none fits "
                  "(a wrong calibration, or too little motion).\n\n" + "\n".join(lines),
                  "Apply anyway", lambda: self._keep_synced(offsets, lines), "Keep the offsets")
        self.sync_done.emit(offsets)

    def _keep_synced(self, offsets: tuple[int, ...], lines: list[str]) -> None:
        self.model.set_offsets(tuple(offsets))
        try:
            backup = self.model.save(backup=True)
        except ChromocapError as exc:
            self.show_error(str(exc), "Cannot save the offsets")
            return
        kept = f" (previous file kept as {backup.name})" if backup else ""
        self.status(f"auto-synced: offsets {', '.join(str(o) for o in offsets)} saved to session.toml{kept}")
        self.show_message("\n".join(lines) + "\n\nFine-tune with the pane sliders and Sync here if needed.",
                          "Auto-sync")

    def _on_sync_cancelled(self) -> None:
        self._set_busy(False)
        self.status("auto-sync cancelled; the offsets were left as they were")
        self.sync_done.emit(None)

    def _on_sync_failed(self, message: str) -> None:
        self._set_busy(False)
        self.status("auto-sync failed")
        self.show_error(message, "Auto-sync failed")
        self.sync_done.emit(None)

    def _ask(self, title: str, text: str, yes: str, on_yes, no: str) -> QMessageBox:
        """A non-blocking question with two buttons; `on_yes` runs when the first is chosen."""
        box = QMessageBox(QMessageBox.Icon.Question, title, text, QMessageBox.StandardButton.NoButton, self)
        accept = box.addButton(yes, QMessageBox.ButtonRole.AcceptRole)
        box.addButton(no, QMessageBox.ButtonRole.RejectRole)
        box.setWindowModality(Qt.WindowModality.WindowModal)
        box.buttonClicked.connect(lambda button: on_yes() if button is accept else None)
        self.last_message = text
        self.question = box
        box.open()
        return box

    def _remember_recent(self, folder: Path) -> None:
        recent = [str(folder)] + [p for p in self._recent() if p != str(folder)]
        self.settings.setValue(RECENT_KEY, recent[:MAX_RECENT])
        self._update_recent_menu()

    def _recent(self) -> list[str]:
        value = self.settings.value(RECENT_KEY, [])
        if isinstance(value, str):
            value = [value]
        return [str(v) for v in value or []]

    def _update_recent_menu(self) -> None:
        self.recent.clear()
        for path in self._recent():
            self.recent.addAction(path, lambda p=path: self.open_session(p))
        self.recent.setEnabled(bool(self._recent()))

    # ----- frames ---------------------------------------------------------------------------

    def _request_preview(self) -> None:
        if self.model.session is None:
            return
        self._request_id += 1
        self.frame_worker.request(PreviewRequest(
            self._request_id, self.model.frame, self.model.offsets, self.model.detection,
            segmentation=self.detection_panel.segmentation.isChecked(),
        ))
        for pane, offset in zip(self.panes, self.model.offsets, strict=True):
            pane.set_position(self.model.frame, offset)

    def _on_offsets(self) -> None:
        self._request_preview()

    def _on_options(self) -> None:
        if self._preview is not None and self.detection_panel.segmentation.isChecked() \
                and self._preview.cameras and self._preview.cameras[0].segmentation is None:
            self._request_preview()  # the segmentation has to be computed
        elif self._preview is not None:
            self._show(self._preview)

    def _on_frame_analysed(self, preview: FramePreview) -> None:
        if preview.request_id <= self._shown_id:
            return  # a reply to an older request, overtaken
        self._shown_id = preview.request_id
        self._preview = preview
        self._show(preview)

    def _show(self, preview: FramePreview) -> None:
        panel = self.detection_panel
        for pane, view, camera in zip(self.panes, preview.cameras, self.model.cameras, strict=True):
            pane.show_preview(view, camera, preview.joints, panel.show_blobs.isChecked(),
                              panel.segmentation.isChecked(), panel.skeleton.isChecked())
        self.skeleton.show_joints(preview.joints)
        self.frame_shown.emit(preview)

    # ----- processing -----------------------------------------------------------------------

    def start_processing(self) -> None:
        if self.model.session is None or self.cancel_action.isEnabled():
            return
        if self.model.dirty and not self.save_session(backup=True):
            return
        self._set_busy(True)
        self.status("processing…")
        self.process_worker.reset()
        self._process_in_worker.emit(self.model.edited_session())

    def cancel_processing(self) -> None:
        self.process_worker.cancel()
        self.sync_worker.cancel()
        self.status("cancelling…")

    def _on_progress(self, done: int, total: int) -> None:
        self.progress.setRange(0, max(total, 1))
        self.progress.setValue(done)

    def _finish_processing(self, message: str) -> None:
        self._set_busy(False)
        self.status(message)

    def _on_processed(self, result: ProcessResult, written: list[Path]) -> None:
        self._finish_processing(f"processed: {result.summary()}; wrote {written[0].parent}")
        self.model.set_result(result)
        if result.warnings:
            self.show_warning("\n\n".join(f"warning: {w}" for w in result.warnings), "Check this take")
        self.processing_done.emit(result)

    def _on_process_cancelled(self) -> None:
        self._finish_processing("processing cancelled; nothing was written")
        self.processing_done.emit(None)

    def _on_process_failed(self, message: str) -> None:
        self._finish_processing("processing failed")
        self.show_error(message, "Processing failed")
        self.processing_done.emit(None)

    def _on_result(self) -> None:
        self.frame_worker.set_result(self.model.result)
        self.export_action.setEnabled(self.model.session is not None)
        self._request_preview()

    # ----- calibration ----------------------------------------------------------------------

    def start_calibration(self, steps: tuple[str, ...] | None) -> None:
        """Run calibration steps (or refine) on the open session off the GUI thread."""
        if self.model.session is None or self.calibrate_panel.cancel.isEnabled():
            return
        if self.model.dirty and not self.save_session(backup=True):
            return
        self.calibrate_panel.set_running(True)
        self.status("calibrating…")
        self.calibrate_worker.reset()
        self._calibrate_in_worker.emit(self.model.edited_session(), steps)

    def _on_calibrate_progress(self, done: int, total: int) -> None:
        self.calibrate_panel.show_progress(done, total)

    def _on_calibrated(self, lines: list[str]) -> None:
        self.calibrate_panel.set_running(False)
        self.calibrate_panel.show_lines(lines)
        self.status(lines[-1])
        self.open_session(self.model.folder)  # the cameras have changed
        self.calibration_done.emit(lines)

    def _on_calibrate_cancelled(self) -> None:
        self.calibrate_panel.set_running(False)
        self.status("calibration cancelled; calibration.toml was left as it was")
        self.calibration_done.emit(None)

    def _on_calibrate_failed(self, message: str) -> None:
        self.calibrate_panel.set_running(False)
        self.calibrate_panel.show_lines([message])
        self.status("calibration failed")
        self.show_error(message, "Calibration failed")
        self.calibration_done.emit(None)

    # ----- export ---------------------------------------------------------------------------

    def export(self) -> Path | None:
        """Ask for a file and a format (`EXPORT_FORMATS`: CSM, C3D, TRC, BVH, joints.csv, each with its
        options) and write the processed take there; returns the path written."""
        if self.model.result is None:
            self.show_error("Process the session first: there is no take to export yet.", "Nothing to export")
            return None
        start = str((self.model.folder or Path.home()) / f"{self.model.session.name}.csm")
        path, chosen = QFileDialog.getSaveFileName(self, "Export the take", start, ";;".join(EXPORT_FORMATS))
        if not path:
            return None
        target = Path(path)
        suffix, options = EXPORT_FORMATS.get(chosen, next(iter(EXPORT_FORMATS.values())))
        if target.suffix.lower() != suffix:
            target = target.with_name(target.name + suffix)
        result = self.model.result
        try:
            written = write_motion(motion_from_track(result.track, result.errors), target, options)
        except ChromocapError as exc:
            self.show_error(str(exc), "Export failed")
            return None
        self.show_message(f"Wrote {target} ({written}; {chosen.split(' (')[0]})", "Exported")
        return target

    # ----- messages -------------------------------------------------------------------------

    def _toggle_3d(self, checked: bool) -> None:
        if not checked:
            self.skeleton.close_3d()
            return
        if self.skeleton.open_3d() is None:
            self.view_3d_action.setChecked(False)
            self.status("the 3D view needs OpenGL (PyOpenGL and a display); the front, side and top views show the "
                        "skeleton")

    def status(self, text: str) -> None:
        self.status_label.setText(text)
        log.info(text)

    def show_error(self, text: str, title: str = "Chromocap") -> None:
        """A non-blocking error dialog; the application stays usable."""
        self._message(QMessageBox.Icon.Critical, title, text)

    def show_message(self, text: str, title: str = "Chromocap") -> None:
        self._message(QMessageBox.Icon.Information, title, text)

    def show_warning(self, text: str, title: str = "Chromocap") -> None:
        self._message(QMessageBox.Icon.Warning, title, text)

    def _on_unexpected_error(self, text: str) -> None:
        if self.cancel_action.isEnabled():
            self._finish_processing("processing failed")
        self.show_error(text, "Unexpected error")

    def _message(self, icon: QMessageBox.Icon, title: str, text: str) -> None:
        self.last_message = text
        box = QMessageBox(icon, title, text, QMessageBox.StandardButton.Ok, self)
        box.setWindowModality(Qt.WindowModality.WindowModal)
        box.finished.connect(lambda _=0, b=box: self.dialogs.remove(b) if b in self.dialogs else None)
        self.dialogs.append(box)
        box.open()

    def _on_dirty(self, dirty: bool) -> None:
        name = self.model.session.name if self.model.session is not None else ""
        self.setWindowTitle(f"Chromocap — {name}{' *' if dirty else ''}")

    # ----- layout and shutdown --------------------------------------------------------------

    def _restore_layout(self) -> None:
        geometry = self.settings.value("window/geometry")
        state = self.settings.value("window/state")
        splitter = self.settings.value("window/splitter")
        if geometry is not None:
            self.restoreGeometry(geometry)
        else:
            self.resize(1500, 950)
        if state is not None:
            self.restoreState(state)
        else:  # the panels' own size hints would take a third of the window from the video panes
            self.resizeDocks([self.detection_dock], [DOCK_WIDTH], Qt.Orientation.Horizontal)
        if splitter is not None:
            self.splitter.restoreState(splitter)
        else:
            self.splitter.setSizes([600, 330])

    def closeEvent(self, event) -> None:  # noqa: N802 (Qt override)
        if self.model.dirty and not self._settle_unsaved():
            event.ignore()
            return
        self.settings.setValue("window/geometry", self.saveGeometry())
        self.settings.setValue("window/state", self.saveState())
        self.settings.setValue("window/splitter", self.splitter.saveState())
        self.shutdown()
        super().closeEvent(event)

    def _settle_unsaved(self) -> bool:
        """Ask what to do with unsaved offsets, settings or corrections; False to stay open."""
        buttons = QMessageBox.StandardButton
        answer = QMessageBox.question(
            self, "Unsaved changes",
            f"The offsets, detection settings or corrections of {self.model.session.name} have changed. "
            "Save them to session.toml before closing?",
            buttons.Save | buttons.Discard | buttons.Cancel, buttons.Save,
        )
        if answer == buttons.Save:
            return self.save_session(backup=True)
        return answer == buttons.Discard

    def shutdown(self) -> None:
        """Stop the workers and join their threads (also on aboutToQuit); safe to call twice."""
        if self._stopped:
            return
        self._stopped = True
        for worker in (self.process_worker, self.calibrate_worker, self.sync_worker):
            worker.cancel()
        for thread in (self.frame_thread, self.process_thread, self.calibrate_thread, self.sync_thread):
            thread.stop()
        self.frame_worker.close()  # its thread has stopped: stop its preview process too
        self.skeleton.close_3d()
