"""Line segments, circles and texts drawn over a pyqtgraph view: bones, blobs, joints, their names.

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
from PySide6.QtGui import QBrush, QFont, QFontMetricsF, QPainter, QPen, QStaticText, QTransform
from PySide6.QtWidgets import QGraphicsItem


class _Overlay(QGraphicsItem):
    """What the three share: the points, their bounds for the view's auto-range, and a bounding
    rectangle padded by `pad_pixels` screen pixels (pens and pixel-sized circles reach past the points)."""

    def __init__(self, pad_pixels: float) -> None:
        super().__init__()
        self._xy = np.zeros((0, 2))
        self._rect = QRectF()
        self._pad_pixels = pad_pixels

    def points(self) -> tuple[np.ndarray, np.ndarray]:
        """(x, y) of the points drawn, in the view's coordinates."""
        return self._xy[:, 0].copy(), self._xy[:, 1].copy()

    def _set_points(self, x, y, reach: list[float] | None = None) -> None:
        """Keep the points (non-finite ones are not drawn) and bound them, each widened by `reach`
        (view units) and all by the padding."""
        self._xy = np.column_stack([np.asarray(x, float).reshape(-1), np.asarray(y, float).reshape(-1)])
        # A few dozen points: plain floats cost less here than numpy's calls.
        reach = reach if reach is not None else [0.0] * len(self._xy)
        kept = [(px, py, r) for (px, py), r in zip(self._xy.tolist(), reach, strict=True)
                if math.isfinite(px) and math.isfinite(py)]
        self.prepareGeometryChange()
        if not kept:
            self._rect = QRectF()
        else:
            pad = self._pad_pixels * self._view_units_per_pixel()
            left = min(px - r for px, _, r in kept) - pad
            right = max(px + r for px, _, r in kept) + pad
            top = min(py - r for _, py, r in kept) - pad
            bottom = max(py + r for _, py, r in kept) + pad
            self._rect = QRectF(left, top, right - left, bottom - top)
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
        ends = self._xy.tolist()
        self._lines = [QLineF(x0, y0, x1, y1) for (x0, y0), (x1, y1) in zip(ends[0::2], ends[1::2], strict=False)
                       if math.isfinite(x0 + y0 + x1 + y1)]

    def paint(self, painter, option, widget=None) -> None:
        if self._lines:
            painter.setRenderHint(QPainter.RenderHint.Antialiasing)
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
        count = len(np.asarray(x).reshape(-1))
        sized = self._pixel_radius is None and radii is not None
        radii = np.asarray(radii, float).reshape(-1).tolist() if sized else [self._pixel_radius or 0.0] * count
        brushes = brushes if brushes is not None else [QBrush()] * count
        if not len(pens) == len(brushes) == len(radii) == count:
            raise ValueError(f"{count} circles need as many pens, brushes and radii")
        self._set_points(x, y, radii if sized else None)
        self._circles = [(QPointF(px, py), r, pen, brush) for (px, py), r, pen, brush
                         in zip(self._xy.tolist(), radii, pens, brushes, strict=True)
                         if math.isfinite(px) and math.isfinite(py)]

    def paint(self, painter, option, widget=None) -> None:
        if not self._circles:
            return
        painter.setRenderHint(QPainter.RenderHint.Antialiasing)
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


class Labels(_Overlay):
    """Texts that keep their size on screen whatever the zoom, each with its bottom-left corner at a
    point of the view (one item for all of a pane's joint names: a pyqtgraph TextItem each cost more to
    move than the rest of the pane's overlays together)."""

    MARGIN_PIXELS = 4.0
    """Air around each text, inside its box (what a pyqtgraph TextItem leaves, which these replace)."""

    def __init__(self, font: QFont) -> None:
        super().__init__(pad_pixels=0.0)  # set with the texts, which reach past their corners
        self._font = font
        self._metrics = QFontMetricsF(font)
        self._static: dict[str, QStaticText] = {}
        self._texts: list[tuple[QPointF, QStaticText, QPen]] = []
        self._names: list[str] = []
        self._sizes: dict[str, tuple[float, float]] = {}

    def size(self, text: str) -> tuple[float, float]:
        """(width, height) of `text`'s box on screen (the text and its margin), in pixels."""
        if text not in self._sizes:
            air = 2 * self.MARGIN_PIXELS
            self._sizes[text] = (self._metrics.horizontalAdvance(text) + air, self._metrics.height() + air)
        return self._sizes[text]

    def set_data(self, x, y, texts: list[str], pens: list[QPen]) -> None:
        """x, y : (N,) bottom-left corners in the view's coordinates; texts : N strings; pens : their colours."""
        if not len(texts) == len(pens) == len(np.asarray(x).reshape(-1)):
            raise ValueError(f"{len(texts)} labels need as many corners and pens")
        self._pad_pixels = max((sum(self.size(t)) for t in texts), default=0.0) + 2
        self._set_points(x, y)
        for text in texts:
            if text not in self._static:
                self._static[text] = QStaticText(text)
                self._static[text].prepare(font=self._font)
        self._names = list(texts)
        self._texts = [(QPointF(px, py), self._static[text], pen) for (px, py), text, pen
                       in zip(self._xy.tolist(), texts, pens, strict=True) if math.isfinite(px) and math.isfinite(py)]

    def texts(self) -> list[str]:
        """The texts shown, in the order given."""
        return list(self._names)

    def screen_boxes(self, to_screen: QTransform) -> list[QRectF]:
        """Where each text's box lies on screen, `to_screen` mapping this item's coordinates there."""
        boxes = []
        for corner, static, _ in self._texts:
            at = to_screen.map(corner)
            width, height = self.size(static.text())
            boxes.append(QRectF(at.x(), at.y() - height, width, height))
        return boxes

    def paint(self, painter, option, widget=None) -> None:
        if not self._texts:
            return
        to_screen = painter.transform()
        painter.resetTransform()
        painter.setFont(self._font)
        for box, (_, static, pen) in zip(self.screen_boxes(to_screen), self._texts, strict=True):
            painter.setPen(pen)
            painter.drawStaticText(box.topLeft() + QPointF(self.MARGIN_PIXELS, self.MARGIN_PIXELS), static)
        painter.setTransform(to_screen)
