"""A video frame in a pyqtgraph view, drawn in the byte order Qt's painter draws fastest."""

from __future__ import annotations

import numpy as np
from PySide6.QtCore import QRectF
from PySide6.QtGui import QImage
from PySide6.QtWidgets import QGraphicsItem


class FrameImage(QGraphicsItem):
    """One image, pixel (0, 0) covering [0, 1] x [0, 1] of its parent's coordinates.

    It takes (H, W, 4) uint8 BGRA, which is the memory layout of a QImage of
    format RGB32 on a little-endian machine, so the painter scales it straight
    from the array: pyqtgraph's ImageItem hands the painter RGB888, which the
    painter converts on every repaint (4x the time of this, about a millisecond
    a pane on a slow 2-core machine).
    """

    def __init__(self) -> None:
        super().__init__()
        self.bgra: np.ndarray | None = None
        self._qimage: QImage | None = None
        self._rect = QRectF()

    def set_bgra(self, bgra: np.ndarray) -> None:
        """Show `bgra` ((H, W, 4) uint8, its fourth channel ignored); the array is kept, not copied."""
        bgra = np.ascontiguousarray(bgra, dtype=np.uint8)
        if bgra.ndim != 3 or bgra.shape[2] != 4:
            raise ValueError(f"expected an (H, W, 4) BGRA image, got shape {bgra.shape}")
        height, width = bgra.shape[:2]
        rect = QRectF(0, 0, width, height)
        if rect != self._rect:
            self.prepareGeometryChange()
            self._rect = rect
        self.bgra = bgra
        self._qimage = QImage(bgra.data, width, height, bgra.strides[0], QImage.Format.Format_RGB32)
        self.update()

    def clear(self) -> None:
        """Show nothing."""
        self.bgra, self._qimage = None, None
        self.update()

    def rgb(self) -> np.ndarray | None:
        """The image shown, as (H, W, 3) uint8 RGB (a copy), or None."""
        return None if self.bgra is None else np.ascontiguousarray(self.bgra[..., 2::-1])

    def boundingRect(self) -> QRectF:  # noqa: N802 (Qt's name)
        return self._rect

    def paint(self, painter, option, widget=None) -> None:
        if self._qimage is not None:
            painter.drawImage(self._rect, self._qimage)
