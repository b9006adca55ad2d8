"""Line segments and circles drawn over a pyqtgraph view: bones, blobs, joints.

pyqtgraph's PlotDataItem and ScatterPlotItem do far more than these overlays
need (downsampling, symbols drawn to an atlas, per-point spot objects); on a
slow 2-core machine setting a dozen points in one cost 0.4-0.9 ms, 18 times a
frame while scrubbing. These keep the points and draw them with a handful of
painter calls.
"""

from __future__ import annotations

import math

import numpy as np
from PySide6.QtCore import QLineF, QPointF, QRectF
from PySide6.QtGui import QBrush, QPen
from PySide6.QtWidgets import QGraphicsItem


class _Overlay(QGraphicsItem):
    """What both share: the points, their bounds for the view's auto-range, and a bounding
    rectangle padded by `pad_pixels` screen pixels (pens and pixel-sized circles reach past the points)."""

    def __init__(self, pad_pixels: float) -> None:
        super().__init__()
        self._xy = np.zeros((0, 2))
        self._rect = QRectF()
        self._pad_pixels = pad_pixels

    def points(self) -> tuple[np.ndarray, np.ndarray]:
        """(x, y) of the points drawn, in the view's coordinates."""
        return self._xy[:, 0].copy(), self._xy[:, 1].copy()

    def _set_points(self, x, y, reach: np.ndarray | None = None) -> None:
        """Keep the points (non-finite ones are not drawn) and bound them, each widened by `reach`
        (view units) and all by the padding."""
        xy = np.column_stack([np.asarray(x, float).reshape(-1), np.asarray(y, float).reshape(-1)])
        self._xy = xy
        finite = np.all(np.isfinite(xy), axis=1)
        self.prepareGeometryChange()
        if not finite.any():
            self._rect = QRectF()
        else:
            near = np.zeros(len(xy)) if reach is None else np.asarray(reach, float).reshape(-1)
            low = (xy[finite] - near[finite, None]).min(axis=0)
            high = (xy[finite] + near[finite, None]).max(axis=0)
            pad = self._pad_pixels * self._view_units_per_pixel()
            self._rect = QRectF(low[0] - pad, low[1] - pad, high[0] - low[0] + 2 * pad, high[1] - low[1] + 2 * pad)
        self.update()

    def _view_units_per_pixel(self) -> float:
        """This item's units per screen pixel in the first view showing it (1 where none does yet)."""
        scene = self.scene()
        views = scene.views() if scene is not None else []
        if not views:
            return 1.0
        scale = abs(self.deviceTransform(views[0].viewportTransform()).determinant())
        return 1.0 / math.sqrt(scale) if scale > 0 else 1.0

    def boundingRect(self) -> QRectF:  # noqa: N802 (Qt's name)
        return self._rect

    def dataBounds(self, axis: int, frac: float = 1.0, orthoRange=None):  # noqa: N802, N803 (pyqtgraph's names)
        """(low, high) of the points along `axis` (0: x, 1: y), for pyqtgraph's auto-range; None if none."""
        values = self._xy[:, axis]
        values = values[np.isfinite(values)]
        return (float(values.min()), float(values.max())) if len(values) else None

    def pixelPadding(self) -> float:  # noqa: N802 (pyqtgraph's name)
        return self._pad_pixels


class Segments(_Overlay):
    """Line segments in one pen: points 0-1, 2-3, ... are each one segment."""

    def __init__(self, pen: QPen) -> None:
        super().__init__(pad_pixels=pen.widthF() + 1)
        self._pen = pen
        self._lines: list[QLineF] = []

    def set_data(self, x, y) -> None:
        """x, y : (2N,) end points in the view's coordinates; a segment with a non-finite end is left out."""
        self._set_points(x, y)
        pairs = self._xy[: len(self._xy) // 2 * 2].reshape(-1, 4)
        pairs = pairs[np.all(np.isfinite(pairs), axis=1)]
        self._lines = [QLineF(*p) for p in pairs.tolist()]

    def paint(self, painter, option, widget=None) -> None:
        if self._lines:
            painter.setPen(self._pen)
            painter.drawLines(self._lines)


class Circles(_Overlay):
    """Circles, each in its own pen and brush: sized in the view's units (a ball's outline in an image),
    or, with `pixel_radius`, a fixed size on screen whatever the zoom (a joint in a plot)."""

    def __init__(self, pixel_radius: float | None = None, pen_pixels: float = 2.0) -> None:
        super().__init__(pad_pixels=(pixel_radius or 0.0) + pen_pixels + 1)
        self._pixel_radius = pixel_radius
        self._circles: list[tuple[QPointF, float, QPen, QBrush]] = []

    def set_data(self, x, y, pens: list[QPen], brushes: list[QBrush] | None = None, radii=None) -> None:
        """x, y : (N,) centres in the view's coordinates; pens : N pens; brushes : N brushes (None: hollow);
        radii : (N,) in the view's units (ignored with `pixel_radius`)."""
        reach = None if self._pixel_radius is not None or radii is None else np.asarray(radii, float)
        self._set_points(x, y, reach)
        count = len(self._xy)
        radii = [self._pixel_radius] * count if reach is None else reach.reshape(-1).tolist()
        brushes = brushes if brushes is not None else [QBrush()] * count
        if not len(pens) == len(brushes) == len(radii) == count:
            raise ValueError(f"{count} circles need as many pens, brushes and radii")
        finite = np.all(np.isfinite(self._xy), axis=1).tolist()
        self._circles = [(QPointF(*xy), r, pen, brush) for xy, r, pen, brush, ok
                         in zip(self._xy.tolist(), radii, pens, brushes, finite, strict=True) if ok]

    def paint(self, painter, option, widget=None) -> None:
        if not self._circles:
            return
        if self._pixel_radius is None:
            for centre, radius, pen, brush in self._circles:
                painter.setPen(pen)
                painter.setBrush(brush)
                painter.drawEllipse(centre, radius, radius)
            return
        to_screen = painter.transform()
        painter.resetTransform()  # on screen, where the radius is in pixels
        for centre, radius, pen, brush in self._circles:
            painter.setPen(pen)
            painter.setBrush(brush)
            painter.drawEllipse(to_screen.map(centre), radius, radius)
        painter.setTransform(to_screen)
