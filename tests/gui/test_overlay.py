"""The overlay items (bones, blobs, joints): what they keep, their bounds, and what they draw."""

from __future__ import annotations

import numpy as np
import pytest
from PySide6.QtCore import QRectF, Qt
from PySide6.QtGui import QBrush, QColor, QImage, QPainter, QPen
from PySide6.QtWidgets import QGraphicsScene

from chromocap.gui.overlay import Circles, Labels, Segments


def cosmetic_pen(colour, width=1.0):
    pen = QPen(QColor(*colour))
    pen.setWidthF(width)
    pen.setCosmetic(True)
    return pen


def rendered(item, source: QRectF, size=(200, 200)) -> np.ndarray:
    """(H, W, 3) RGB of the scene holding `item`, its `source` rectangle drawn into `size` pixels."""
    scene = QGraphicsScene()
    scene.addItem(item)
    image = QImage(size[0], size[1], QImage.Format.Format_RGB32)
    image.fill(QColor(0, 0, 0))
    painter = QPainter(image)
    scene.render(painter, QRectF(0, 0, *size), source, Qt.AspectRatioMode.IgnoreAspectRatio)
    painter.end()
    bgra = np.frombuffer(image.constBits(), np.uint8).reshape(size[1], size[0], 4)
    return bgra[..., 2::-1].copy()


def test_segments_leave_out_a_segment_with_a_missing_end_and_bound_the_rest(qapp):
    bones = Segments(cosmetic_pen((255, 255, 255)))
    bones.set_data([0, 10, 20, np.nan, 5, 5], [0, 10, 0, 0, -5, 30])
    x, y = bones.points()
    assert len(x) == 6 and np.isnan(x[3])
    assert len(bones._lines) == 2  # the (20, 0)-(nan, 0) segment is not drawn
    box = bones.boundingRect()
    assert box.contains(QRectF(0, -5, 10, 35))
    assert bones.dataBounds(0) == (0.0, 20.0) and bones.dataBounds(1) == (-5.0, 30.0)
    bones.set_data([], [])
    assert bones.boundingRect().isEmpty() and bones.dataBounds(0) is None


def test_circles_in_view_units_are_bounded_by_their_radii_and_need_a_pen_each(qapp):
    blobs = Circles()
    blobs.set_data([100, 140], [50, 60], pens=[cosmetic_pen((255, 0, 0))] * 2, radii=[5, 12])
    box = blobs.boundingRect()
    assert box.contains(QRectF(95, 45, 57, 27))
    with pytest.raises(ValueError, match="2 circles"):
        blobs.set_data([1, 2], [1, 2], pens=[cosmetic_pen((255, 0, 0))], radii=[1, 1])


def test_circles_are_drawn_at_their_centres_in_their_colours(qapp):
    blobs = Circles()
    blobs.set_data([50, 150], [100, 100], pens=[cosmetic_pen((255, 0, 0), 2), cosmetic_pen((0, 0, 255), 2)],
                   radii=[20, 20])
    rgb = rendered(blobs, QRectF(0, 0, 200, 200))
    assert rgb[100, 70, 0] > 150 and rgb[100, 70, 2] < 60  # the red ring, 20 to the right of (50, 100)
    assert rgb[100, 170, 2] > 150 and rgb[100, 170, 0] < 60  # the blue one
    assert rgb[100, 50].max() < 30 and rgb[100, 100].max() < 30  # hollow, nothing between


def test_pixel_sized_circles_keep_their_size_on_screen_whatever_the_scale(qapp):
    for scale in (1.0, 10.0):  # the same dot, the scene drawn at 1 and at 10 pixels a unit
        joints = Circles(pixel_radius=5, pen_pixels=1)
        joints.set_data([10 / scale], [10 / scale], pens=[cosmetic_pen((0, 0, 0))],
                        brushes=[QBrush(QColor(0, 255, 0))])
        rgb = rendered(joints, QRectF(0, 0, 20 / scale, 20 / scale), size=(20, 20))
        green = np.argwhere(rgb[..., 1] > 128)
        width = green[:, 1].max() - green[:, 1].min() + 1
        assert 7 <= width <= 10, (scale, width)
        assert rgb[10, 10, 1] > 200  # filled at the centre


def test_labels_keep_their_size_on_screen_and_are_drawn_inside_their_boxes(qapp):
    from PySide6.QtGui import QFont, QTransform

    font = QFont()
    font.setPointSize(8)
    for scale in (1.0, 4.0):
        labels = Labels(font)
        labels.set_data([20 / scale, 20 / scale], [40 / scale, 80 / scale], ["LWRI", "RANK"],
                        [cosmetic_pen((0, 255, 0)), cosmetic_pen((255, 0, 255))])
        assert labels.texts() == ["LWRI", "RANK"]
        boxes = labels.screen_boxes(QTransform.fromScale(scale, scale))
        width, height = labels.size("LWRI")
        assert width > 2 * Labels.MARGIN_PIXELS + 10 and height > 2 * Labels.MARGIN_PIXELS + 5
        assert (boxes[0].left(), boxes[0].bottom()) == pytest.approx((20, 40))  # the corner is the bottom-left
        rgb = rendered(labels, QRectF(0, 0, 200 / scale, 200 / scale))
        green = np.argwhere(rgb[..., 1] > 128)
        assert len(green) > 10
        for (row, col) in green:
            assert boxes[0].contains(col + 0.5, row + 0.5) or boxes[1].contains(col + 0.5, row + 0.5)
        magenta = np.argwhere((rgb[..., 0] > 128) & (rgb[..., 1] < 80))
        assert len(magenta) > 10 and all(boxes[1].contains(c + 0.5, r + 0.5) for r, c in magenta)
    with pytest.raises(ValueError, match="2 labels"):
        labels.set_data([1], [1], ["A", "B"], [cosmetic_pen((0, 0, 0))] * 2)
