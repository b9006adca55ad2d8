"""Inspect and correct: one joint's trajectory over the take, and label corrections."""

from __future__ import annotations

import numpy as np
import pyqtgraph as pg
from PySide6.QtCore import Qt
from PySide6.QtWidgets import (
    QComboBox,
    QFormLayout,
    QGroupBox,
    QHBoxLayout,
    QListWidget,
    QPushButton,
    QSpinBox,
    QVBoxLayout,
    QWidget,
)

from chromocap.core.cleanup import FILLED
from chromocap.core.corrections import LabelCorrection
from chromocap.core.skeleton import JOINTS
from chromocap.gui.session_model import SessionModel

ACTION_LABELS = {"swap": "swap with", "reassign": "is really", "clear": "clear"}


class TrajectoryPanel(QWidget):
    """x, y, z and reprojection error of the chosen joint over time; filled frames
    and bone-length jumps marked; click to seek. Below, label corrections."""

    def __init__(self, model: SessionModel, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.model = model
        self.joint = QComboBox()
        self.joint.addItems(JOINTS)
        self.joint.setObjectName("trajectory-joint")
        self.graphics = pg.GraphicsLayoutWidget()
        self.graphics.setMinimumHeight(260)
        self.plots, self.curves, self.filled, self.jumps = [], [], [], []
        for index, label in enumerate(("x (mm)", "y (mm)", "z (mm)", "error (px)")):
            # Two by two, so that each plot keeps a usable height in the lower tab.
            plot = self.graphics.addPlot(row=index // 2, col=index % 2)
            plot.setLabel("left", label)
            plot.showGrid(x=True, y=True, alpha=0.2)
            if self.plots:
                plot.setXLink(self.plots[0])
            curve = pg.PlotDataItem(connect="finite", pen=pg.mkPen(200, 200, 255))
            filled = pg.ScatterPlotItem(size=5, brush=pg.mkBrush(255, 170, 0), pen=None)
            jumps = pg.ScatterPlotItem(size=8, symbol="x", brush=pg.mkBrush(255, 60, 60), pen=pg.mkPen(255, 60, 60))
            for item in (curve, filled, jumps):
                plot.addItem(item)
            self.plots.append(plot)
            self.curves.append(curve)
            self.filled.append(filled)
            self.jumps.append(jumps)
        for plot in self.plots[2:]:
            plot.setLabel("bottom", "session frame (orange: filled, red ×: bone length jump)")
        self.graphics.scene().sigMouseClicked.connect(self._on_plot_clicked)
        self.cursors = []
        for plot in self.plots:
            line = pg.InfiniteLine(angle=90, movable=True, pen=pg.mkPen(255, 255, 255, 120))
            line.sigPositionChangeFinished.connect(self._on_cursor)
            plot.addItem(line)
            self.cursors.append(line)

        self.camera = QComboBox()
        self.action = QComboBox()
        for key, text in ACTION_LABELS.items():
            self.action.addItem(text, key)
        self.other = QComboBox()
        self.other.addItems(JOINTS)
        self.first = QSpinBox()
        self.last = QSpinBox()
        self.apply = QPushButton("Add correction")
        self.apply.setObjectName("add-correction")
        self.listing = QListWidget()
        self.remove = QPushButton("Remove")
        box = QGroupBox("Correct a label (applied when the session is processed again)")
        form = QFormLayout(box)
        what = QHBoxLayout()
        what.addWidget(self.camera)
        what.addWidget(self.action)
        what.addWidget(self.other)
        self.from_here = QPushButton("from here")
        self.from_here.clicked.connect(lambda: self.first.setValue(self.model.frame))
        self.to_here = QPushButton("to here")
        self.to_here.clicked.connect(lambda: self.last.setValue(self.model.frame))
        frames = QHBoxLayout()
        for w in (self.first, self.from_here, self.last, self.to_here):
            frames.addWidget(w)
        form.addRow("in camera", what)
        form.addRow("frames", frames)
        form.addRow(self.apply)
        form.addRow(self.listing)
        form.addRow(self.remove)
        left = QVBoxLayout()
        left.addWidget(self.joint)
        left.addWidget(self.graphics, 1)
        layout = QHBoxLayout(self)
        layout.addLayout(left, 3)
        layout.addWidget(box, 1)

        self.joint.currentIndexChanged.connect(self.redraw)
        self.action.currentIndexChanged.connect(lambda: self.other.setEnabled(self.action.currentData() != "clear"))
        self.apply.clicked.connect(self._on_apply)
        self.remove.clicked.connect(self._on_remove)
        model.session_changed.connect(self._on_session)
        model.result_changed.connect(self.redraw)
        model.frame_changed.connect(self._on_frame)
        model.corrections_changed.connect(self._list_corrections)

    def _on_session(self) -> None:
        self.camera.clear()
        if self.model.session is not None:
            self.camera.addItems([c.name for c in self.model.session.cameras])
        for spin in (self.first, self.last):
            spin.setRange(0, max(self.model.frame_count - 1, 0))
        self._list_corrections()
        self.redraw()

    def _on_frame(self, frame: int) -> None:
        for line in self.cursors:
            line.setValue(frame)

    def _on_cursor(self, line: pg.InfiniteLine) -> None:
        self.model.set_frame(int(round(line.value())))

    def _on_plot_clicked(self, event) -> None:
        """A click anywhere in a plot goes to the session frame under the mouse."""
        if event.button() != Qt.MouseButton.LeftButton:
            return
        for plot in self.plots:
            box = plot.getViewBox()
            if box.sceneBoundingRect().contains(event.scenePos()):
                self.model.set_frame(int(round(box.mapSceneToView(event.scenePos()).x())))
                event.accept()
                return

    def redraw(self) -> None:
        result = self.model.result
        j = self.joint.currentIndex()
        if result is None or j < 0:
            for items in (self.curves, self.filled, self.jumps):
                for item in items:
                    item.setData(x=[], y=[])
            return
        frames = result.track.frames.astype(float)
        series = [result.track.joints[:, j, 0], result.track.joints[:, j, 1], result.track.joints[:, j, 2],
                  result.errors[:, j]]
        filled = (result.status[:, j] & FILLED) > 0
        suspect = result.suspect[:, j]
        for values, curve, marks, jumps in zip(series, self.curves, self.filled, self.jumps, strict=True):
            curve.setData(x=frames, y=values)
            # A filled frame has no reprojection error: only the frames with a value get a mark.
            shown = filled & np.isfinite(values)
            marks.setData(x=frames[shown], y=values[shown])
            ok = suspect & np.isfinite(values)
            jumps.setData(x=frames[ok], y=values[ok])

    def correction(self) -> LabelCorrection:
        """The correction the controls describe."""
        first, last = sorted((self.first.value(), self.last.value()))
        action = self.action.currentData()
        other = None if action == "clear" else self.other.currentText()
        return LabelCorrection(self.camera.currentText(), first, last, self.joint.currentText(), action, other)

    def _on_apply(self) -> None:
        try:
            fix = self.correction()
        except ValueError as exc:
            self.window().show_error(str(exc), "Cannot add this correction")
            return
        self.model.add_correction(fix)

    def _on_remove(self) -> None:
        row = self.listing.currentRow()
        if row >= 0:
            self.model.remove_correction(row)

    def _list_corrections(self) -> None:
        self.listing.clear()
        self.listing.addItems([c.describe() for c in self.model.corrections])
