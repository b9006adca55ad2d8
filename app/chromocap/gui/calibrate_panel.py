"""Calibrate the rig from SESSION/calibration/ footage, or refine it from the take: buttons, progress, report."""

from __future__ import annotations

import numpy as np
import pyqtgraph as pg
from PySide6.QtCore import Qt, Signal
from PySide6.QtWidgets import (
    QComboBox,
    QHBoxLayout,
    QLabel,
    QPlainTextEdit,
    QProgressBar,
    QPushButton,
    QSlider,
    QVBoxLayout,
    QWidget,
)

from chromocap.gui.frame_image import FrameImage
from chromocap.session.preview import bgra_of

STEP_BUTTONS = (
    ("Lenses (board)", ("intrinsics",)),
    ("Poses and scale (wand)", ("extrinsics",)),
    ("Floor (L-frame)", ("floor",)),
    ("All steps with footage", None),
    ("Refine from the take", ("refine",)),
)
"""Button text -> the steps it runs (None: every step whose footage exists)."""


class CalibratePanel(QWidget):
    """Emits `requested(steps)` for a button pressed; shows progress and what the steps measured."""

    requested = Signal(object)
    cancel_requested = Signal()

    def __init__(self, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        layout = QVBoxLayout(self)
        hint = QLabel("Footage in SESSION/calibration/: cam1.board.avi, cam1.wand.avi, cam1.floor.avi, …; "
                      "settings in session.toml [calibration.*].")
        hint.setWordWrap(True)
        layout.addWidget(hint)
        self.buttons: dict[str, QPushButton] = {}
        for text, steps in STEP_BUTTONS:
            button = QPushButton(text)
            button.clicked.connect(lambda _=False, s=steps: self.requested.emit(s))
            layout.addWidget(button)
            self.buttons[text] = button
        self.cancel = QPushButton("Cancel")
        self.cancel.setEnabled(False)
        self.cancel.clicked.connect(self.cancel_requested)
        layout.addWidget(self.cancel)
        self.progress = QProgressBar()
        self.progress.hide()
        layout.addWidget(self.progress)
        self.report = QPlainTextEdit()
        self.report.setReadOnly(True)
        self.report.setPlaceholderText("what each step measured appears here")
        layout.addWidget(self.report, 1)
        self.footage = FootageView()
        layout.addWidget(self.footage, 2)
        self.set_enabled(False)

    def set_enabled(self, enabled: bool) -> None:
        for button in self.buttons.values():
            button.setEnabled(enabled)

    def set_running(self, running: bool) -> None:
        self.set_enabled(not running)
        self.cancel.setEnabled(running)
        self.progress.setVisible(running)
        if running:
            self.progress.setRange(0, 0)

    def show_progress(self, done: int, total: int) -> None:
        self.progress.setRange(0, max(total, 1))
        self.progress.setValue(done)

    def show_lines(self, lines: list[str]) -> None:
        self.report.setPlainText("\n".join(lines))


class FootageView(QWidget):
    """A frame of the calibration footage with what the steps find in it: board corners, wand or
    L-frame balls. Pick the camera, the footage and the frame."""

    def __init__(self, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.session = None
        self.camera = QComboBox()
        self.kind = QComboBox()
        self.kind.addItems(["board", "wand", "floor"])
        self.frame = QSlider(Qt.Orientation.Horizontal)
        self.found = QLabel("")
        self.graphics = pg.GraphicsLayoutWidget()
        self.graphics.setMinimumHeight(160)
        self.graphics.setBackground((0, 0, 0))
        self.view = self.graphics.addViewBox(lockAspect=True, invertY=True, enableMenu=False)
        self.image = FrameImage()
        self.image.setPos(-0.5, -0.5)
        self.view.addItem(self.image)
        self.marks = pg.ScatterPlotItem(size=9, pen=pg.mkPen(255, 200, 60, width=2), brush=None, symbol="o")
        self.marks.setZValue(10)
        self.view.addItem(self.marks)
        row = QHBoxLayout()
        row.addWidget(self.camera)
        row.addWidget(self.kind)
        layout = QVBoxLayout(self)
        layout.setContentsMargins(0, 0, 0, 0)
        layout.addLayout(row)
        layout.addWidget(self.graphics, 1)
        layout.addWidget(self.frame)
        layout.addWidget(self.found)
        self.camera.currentIndexChanged.connect(self._on_choice)
        self.kind.currentIndexChanged.connect(self._on_choice)
        self.frame.valueChanged.connect(self.redraw)

    def set_session(self, session) -> None:
        self.session = session
        self.camera.blockSignals(True)
        self.camera.clear()
        if session is not None:
            self.camera.addItems([c.name for c in session.cameras])
        self.camera.blockSignals(False)
        self._on_choice()

    def _on_choice(self) -> None:
        self.frame.blockSignals(True)
        self.frame.setValue(0)
        self.frame.blockSignals(False)
        self.redraw()

    def redraw(self) -> None:
        from chromocap.errors import ChromocapError
        from chromocap.session.calibrate import footage_frame

        shown = None
        if self.session is not None and self.camera.currentText():
            try:
                shown = footage_frame(self.session, self.camera.currentText(), self.kind.currentText(),
                                      self.frame.value())
            except ChromocapError as exc:
                self.found.setText(str(exc))
                return
        if shown is None:
            self.image.clear()
            self.marks.setData(x=[], y=[])
            self.found.setText(f"no {self.kind.currentText()} footage for this camera")
            return
        self.frame.blockSignals(True)
        self.frame.setRange(0, shown.frame_count - 1)
        self.frame.blockSignals(False)
        self.image.set_bgra(bgra_of(shown.image))
        ok = np.all(np.isfinite(shown.points), axis=1)
        self.marks.setData(x=shown.points[ok, 0], y=shown.points[ok, 1])
        if self.kind.currentText() == "board":
            self.found.setText(f"frame {self.frame.value()}: {int(ok.sum())} board corners found")
        else:
            missing = [n for n, k in zip(shown.names, ok, strict=True) if not k]
            self.found.setText(f"frame {self.frame.value()}: " + (f"no clear {', '.join(missing)} ball"
                                                                   if missing else "every ball found"))
