"""The 2D skeleton viewer: front, side and top orthographic views (and 3D where OpenGL works)."""

from __future__ import annotations

import logging
import os

import numpy as np
import pyqtgraph as pg
from PySide6.QtWidgets import QHBoxLayout, QWidget

from chromocap.core.skeleton import BONE_INDEX, JOINTS
from chromocap.gui.colours import class_rgb

log = logging.getLogger(__name__)

VIEWS = (("front (X–Z)", 0, 2), ("side (Y–Z)", 1, 2), ("top (X–Y)", 0, 1))


class _Projection:
    """One orthographic view: bones, joints in their ball colours, missing joints listed."""

    def __init__(self, title: str, u: int, v: int) -> None:
        self.u, self.v = u, v
        self.plot = pg.PlotWidget(title=title)
        self.plot.setAspectLocked(True)
        self.plot.showGrid(x=True, y=True, alpha=0.2)
        axis = "XYZ"
        self.plot.setLabel("bottom", f"{axis[u]} (mm)")
        self.plot.setLabel("left", f"{axis[v]} (mm)")
        self.bones = pg.PlotDataItem(connect="pairs", pen=pg.mkPen(220, 220, 220, width=2))
        self.joints = pg.ScatterPlotItem(size=10, pen=pg.mkPen(0, 0, 0))
        self.missing = pg.TextItem(color=(255, 120, 120), anchor=(0, 0))
        self._missing_text = ""
        self._missing_at: tuple[float, float] | None = None
        self.cameras = pg.PlotDataItem(connect="pairs", pen=pg.mkPen(90, 170, 255, width=1))
        self.plot.addItem(self.cameras)
        self.plot.addItem(self.bones)
        self.plot.addItem(self.joints)
        self.plot.addItem(self.missing)
        self.plot.setXRange(-1200, 1200)
        self.plot.setYRange(-100 if v == 2 else -1200, 2100 if v == 2 else 1200)

    def show_cameras(self, lines: np.ndarray) -> None:
        """lines : (N, 3) segment end points, millimetres (start, end pairs). Only the top view draws
        them (widening to show the whole rig): seen from the front or side, a frustum's outline would
        lie across the actor."""
        if self.v == 2:
            return
        self.cameras.setData(x=lines[:, self.u], y=lines[:, self.v])
        if len(lines):
            reach = float(np.abs(lines[:, [self.u, self.v]]).max()) + 200.0
            self.plot.setXRange(-reach, reach)
            self.plot.setYRange(-reach, reach)

    def show(self, joints: np.ndarray, brushes: list) -> None:
        ok = np.all(np.isfinite(joints), axis=1)
        pairs = BONE_INDEX[ok[BONE_INDEX].all(axis=1)].ravel()
        self.bones.setData(x=joints[pairs, self.u], y=joints[pairs, self.v])
        self.joints.setData(x=joints[ok, self.u], y=joints[ok, self.v],
                            brush=[b for b, o in zip(brushes, ok, strict=True) if o])
        lost = [JOINTS[j] for j in np.nonzero(~ok)[0]]
        text = "missing: " + " ".join(lost) if lost else ""
        if text != self._missing_text:  # laying text out costs more than all the rest: only on a change
            self.missing.setText(text)
            self._missing_text = text
        corner = (self.plot.viewRange()[0][0], self.plot.viewRange()[1][1])
        if corner != self._missing_at:
            self.missing.setPos(*corner)
            self._missing_at = corner


def _gl_view() -> QWidget | None:
    """A pyqtgraph.opengl view, or None where OpenGL is not available."""
    if os.environ.get("QT_QPA_PLATFORM", "").startswith(("offscreen", "minimal")):
        return None
    try:
        import pyqtgraph.opengl as gl
    except ImportError:
        log.info("PyOpenGL is not installed: no 3D view")
        return None
    view = gl.GLViewWidget()
    view.setCameraPosition(distance=4500, elevation=15, azimuth=30)
    view.opts["center"] = pg.Vector(0, 0, 900)
    grid = gl.GLGridItem()
    grid.setSize(4000, 4000)
    grid.setSpacing(500, 500)
    view.addItem(grid)
    view.bones = gl.GLLinePlotItem(mode="lines", width=2, color=(0.9, 0.9, 0.9, 1), antialias=True)
    view.cameras = gl.GLLinePlotItem(mode="lines", width=1, color=(0.35, 0.67, 1.0, 1), antialias=True)
    view.addItem(view.cameras)
    view.joints = gl.GLScatterPlotItem(size=12)
    view.addItem(view.bones)
    view.addItem(view.joints)
    return view


class SkeletonViews(QWidget):
    """Front, side and top views of the current frame's 3D joints."""

    def __init__(self, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.projections = [_Projection(*v) for v in VIEWS]
        layout = QHBoxLayout(self)
        layout.setContentsMargins(0, 0, 0, 0)
        for p in self.projections:
            layout.addWidget(p.plot, 1)
        self.gl = _gl_view()
        if self.gl is not None:
            self.gl.setMinimumWidth(200)
            layout.addWidget(self.gl, 1)
        self._brushes = [pg.mkBrush(160, 160, 160)] * len(JOINTS)
        self._rgba = np.full((len(JOINTS), 4), 0.7)

    def set_colours(self, class_ids: list[int]) -> None:
        """Colour class of each joint, from the session's [markers]."""
        self._brushes = [pg.mkBrush(class_rgb(c)) for c in class_ids]
        self._rgba = np.array([(*(v / 255 for v in class_rgb(c)), 1.0) for c in class_ids])

    def set_cameras(self, cameras: list) -> None:
        """Draw the rig: each camera's frustum (`core.camera.Camera.frustum`) in every view."""
        lines = np.concatenate([cam.frustum() for cam in cameras]) if cameras else np.zeros((0, 3))
        for p in self.projections:
            p.show_cameras(lines)
        if self.gl is not None:
            self.gl.cameras.setData(pos=lines)

    def show_joints(self, joints: np.ndarray) -> None:
        """joints : (12, 3) millimetres, NaN where missing."""
        for p in self.projections:
            p.show(joints, self._brushes)
        if self.gl is not None:
            ok = np.all(np.isfinite(joints), axis=1)
            pairs = BONE_INDEX[ok[BONE_INDEX].all(axis=1)].ravel()
            self.gl.bones.setData(pos=joints[pairs] if len(pairs) else np.zeros((0, 3)))
            self.gl.joints.setData(pos=joints[ok] if ok.any() else np.zeros((0, 3)), color=self._rgba[ok])
