"""The skeleton viewer: front, side and top orthographic views, and 3D in a window of its own
where OpenGL works."""

from __future__ import annotations

import logging
import os

import numpy as np
import pyqtgraph as pg
from PySide6.QtCore import QElapsedTimer, Qt, QTimer, Signal
from PySide6.QtWidgets import QGraphicsItem, QHBoxLayout, QWidget

from chromocap.core.skeleton import BONE_INDEX, JOINTS
from chromocap.gui.colours import class_rgb
from chromocap.gui.overlay import Circles, Segments

log = logging.getLogger(__name__)

VIEWS = (("front (X–Z)", 0, 2), ("side (Y–Z)", 1, 2), ("top (X–Y)", 0, 1))
GL_INTERVAL_MS = 125
"""The 3D window is redrawn at most this often while frames change (8 times a second)."""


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
        for side in ("left", "bottom"):
            # Drawn once into a picture the view reuses: repainting the grid under the moving joints
            # each frame cost more than the joints themselves.
            self.plot.getAxis(side).setCacheMode(QGraphicsItem.CacheMode.DeviceCoordinateCache)
        self.bones = Segments(pg.mkPen(220, 220, 220, width=2))
        self.joints = Circles(pixel_radius=5, pen_pixels=1)
        self._joint_pen = pg.mkPen(0, 0, 0)
        self.missing = pg.TextItem(color=(255, 120, 120), anchor=(0, 0))
        self._missing_text = ""
        self._missing_at: tuple[float, float] | None = None
        self.cameras = Segments(pg.mkPen(90, 170, 255, width=1))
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
        self.cameras.set_data(lines[:, self.u], lines[:, self.v])
        if len(lines):
            reach = float(np.abs(lines[:, [self.u, self.v]]).max()) + 200.0
            self.plot.setXRange(-reach, reach)
            self.plot.setYRange(-reach, reach)

    def show(self, joints: np.ndarray, brushes: list) -> None:
        ok = np.all(np.isfinite(joints), axis=1)
        pairs = BONE_INDEX[ok[BONE_INDEX].all(axis=1)].ravel()
        self.bones.set_data(joints[pairs, self.u], joints[pairs, self.v])
        self.joints.set_data(joints[ok, self.u], joints[ok, self.v], pens=[self._joint_pen] * int(ok.sum()),
                             brushes=[b for b, o in zip(brushes, ok, strict=True) if o])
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


class Skeleton3DWindow(QWidget):
    """The skeleton in 3D (pyqtgraph.opengl), in a window of its own.

    Inside the main window, one OpenGL widget would put all of that window's
    drawing through OpenGL, which without a graphics card (software OpenGL)
    costs several times the three video panes: scrubbing fell from 35 to 6-8
    frames a second under X (Xvfb). On its own it costs only its own frames, and
    those at most every `GL_INTERVAL_MS`, always ending on the latest pose.
    """

    closed = Signal()

    def __init__(self, view: QWidget) -> None:
        super().__init__(None, Qt.WindowType.Window)
        self.setWindowTitle("Chromocap — 3D skeleton")
        self.view = view
        layout = QHBoxLayout(self)
        layout.setContentsMargins(0, 0, 0, 0)
        layout.addWidget(view)
        self.resize(640, 520)
        self._rgba = np.full((len(JOINTS), 4), 0.7)
        self._joints = np.full((len(JOINTS), 3), np.nan)
        self._clock = QElapsedTimer()
        self._timer = QTimer(self)
        self._timer.setSingleShot(True)
        self._timer.timeout.connect(self._draw)

    def set_colours(self, rgba: np.ndarray) -> None:
        """(12, 4) RGBA 0-1 of each joint's ball."""
        self._rgba = rgba
        self._draw()

    def set_cameras(self, lines: np.ndarray) -> None:
        """(N, 3) frustum segment end points, millimetres."""
        self.view.cameras.setData(pos=lines)

    def show_joints(self, joints: np.ndarray) -> None:
        """joints : (12, 3) millimetres, NaN where missing; drawn now or in a moment (see the class)."""
        self._joints = joints
        if self._timer.isActive():
            return  # the pending drawing will show these joints
        waited = self._clock.elapsed() if self._clock.isValid() else GL_INTERVAL_MS
        if waited >= GL_INTERVAL_MS:
            self._draw()
        else:
            self._timer.start(GL_INTERVAL_MS - waited)

    def _draw(self) -> None:
        joints = self._joints
        self._clock.start()
        ok = np.all(np.isfinite(joints), axis=1)
        pairs = BONE_INDEX[ok[BONE_INDEX].all(axis=1)].ravel()
        self.view.bones.setData(pos=joints[pairs] if len(pairs) else np.zeros((0, 3)))
        self.view.joints.setData(pos=joints[ok] if ok.any() else np.zeros((0, 3)), color=self._rgba[ok])

    def closeEvent(self, event) -> None:  # noqa: N802 (Qt's name)
        self._timer.stop()
        self.closed.emit()
        super().closeEvent(event)


class SkeletonViews(QWidget):
    """Front, side and top views of the current frame's 3D joints; the 3D view in a window on request.

    Emits `closed_3d` when the 3D window is closed (by its title bar or `close_3d`).
    """

    closed_3d = Signal()

    def __init__(self, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.projections = [_Projection(*v) for v in VIEWS]
        layout = QHBoxLayout(self)
        layout.setContentsMargins(0, 0, 0, 0)
        for p in self.projections:
            layout.addWidget(p.plot, 1)
        self.window_3d: Skeleton3DWindow | None = None
        self._brushes = [pg.mkBrush(160, 160, 160)] * len(JOINTS)
        self._rgba = np.full((len(JOINTS), 4), 0.7)
        self._lines = np.zeros((0, 3))
        self._joints = np.full((len(JOINTS), 3), np.nan)

    def set_colours(self, class_ids: list[int]) -> None:
        """Colour class of each joint, from the session's [markers]."""
        self._brushes = [pg.mkBrush(class_rgb(c)) for c in class_ids]
        self._rgba = np.array([(*(v / 255 for v in class_rgb(c)), 1.0) for c in class_ids])
        if self.window_3d is not None:
            self.window_3d.set_colours(self._rgba)

    def set_cameras(self, cameras: list) -> None:
        """Draw the rig: each camera's frustum (`core.camera.Camera.frustum`) in every view."""
        self._lines = np.concatenate([cam.frustum() for cam in cameras]) if cameras else np.zeros((0, 3))
        for p in self.projections:
            p.show_cameras(self._lines)
        if self.window_3d is not None:
            self.window_3d.set_cameras(self._lines)

    def show_joints(self, joints: np.ndarray) -> None:
        """joints : (12, 3) millimetres, NaN where missing."""
        self._joints = joints
        for p in self.projections:
            p.show(joints, self._brushes)
        if self.window_3d is not None and self.window_3d.isVisible():
            self.window_3d.show_joints(joints)

    def open_3d(self) -> Skeleton3DWindow | None:
        """Show the 3D window (made on first use) with the current rig and joints; None where
        OpenGL is not available (no PyOpenGL, or no display)."""
        if self.window_3d is None:
            view = _gl_view()
            if view is None:
                return None
            self.window_3d = Skeleton3DWindow(view)
            self.window_3d.set_cameras(self._lines)
            self.window_3d.closed.connect(self.closed_3d)
        self.window_3d.set_colours(self._rgba)
        self.window_3d.show_joints(self._joints)
        self.window_3d.show()
        self.window_3d.raise_()
        return self.window_3d

    def close_3d(self) -> None:
        """Close the 3D window, if open."""
        if self.window_3d is not None:
            self.window_3d.close()
