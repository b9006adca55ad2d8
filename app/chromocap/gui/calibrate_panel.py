"""Calibrate the rig from SESSION/calibration/ footage, or refine it from the take: buttons, progress, report."""

from __future__ import annotations

from PySide6.QtCore import Signal
from PySide6.QtWidgets import QLabel, QPlainTextEdit, QProgressBar, QPushButton, QVBoxLayout, QWidget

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
