"""One camera's pane: the frame, its blobs and joint labels, the reprojected skeleton, its sync controls."""

from __future__ import annotations

import numpy as np
import pyqtgraph as pg
from PySide6.QtCore import Qt, Signal
from PySide6.QtGui import QFont
from PySide6.QtWidgets import QHBoxLayout, QLabel, QSlider, QSpinBox, QVBoxLayout, QWidget

from chromocap.core.camera import Camera
from chromocap.core.skeleton import BONE_INDEX, JOINTS
from chromocap.gui.colours import SEGMENTATION_BGRA, class_rgb
from chromocap.gui.frame_image import FrameImage
from chromocap.gui.overlay import Circles, Labels, Segments
from chromocap.session.preview import CameraPreview, bgra_of


def place_labels(centres: np.ndarray, radii: np.ndarray, width: float, height: float) -> np.ndarray:
    """Where to put the labels of balls at `centres` (N, 2) with `radii` (N,), image units,
    so that no two labels (`width` x `height`, anchored at their bottom-left) overlap.

    Each label goes to the first place, of: right of the ball and above it,
    right and below, left and above, left and below, that covers neither
    another label nor a ball; failing that, the first that covers no label; a
    label with none free is moved down below the labels that cover it. Balls
    are taken from the top of the image down. Returns (N, 2) anchor positions.
    """
    centres = np.asarray(centres, float).reshape(-1, 2)
    radii = np.asarray(radii, float).reshape(-1)
    # A dozen labels: plain floats and loops cost less here than numpy's calls.
    balls = [(x - r, x + r, y - r, y + r) for (x, y), r in zip(centres.tolist(), radii.tolist(), strict=True)]
    placed: list[list[float] | None] = [None] * len(balls)
    done: list[list[float]] = []

    def covers_label(at: list[float]) -> list[list[float]]:
        return [other for other in done if abs(other[0] - at[0]) < width and abs(other[1] - at[1]) < height]

    def covers_ball(at: list[float]) -> bool:
        # The label spans [x, x + width] x [y - height, y]; a ball its bounding square.
        return any(right > at[0] and left < at[0] + width and bottom > at[1] - height and top < at[1]
                   for left, right, top, bottom in balls)

    for i in np.argsort(centres[:, 1], kind="stable").tolist():
        (x, y), r = centres[i].tolist(), float(radii[i])
        candidates = [[x + r + 2, y - r], [x + r + 2, y + r + height],
                      [x - r - 2 - width, y - r], [x - r - 2 - width, y + r + height]]
        free = [c for c in candidates if not covers_label(c)]
        at = next((c for c in free if not covers_ball(c)), free[0] if free else None)
        if at is None:
            at = candidates[0]
            for _ in range(len(done) + 1):
                covers = covers_label(at)
                if not covers:
                    break
                at[1] = max(other[1] for other in covers) + height
        placed[i] = at
        done.append(at)
    return np.array(placed, float).reshape(-1, 2)


class VideoPane(QWidget):
    """Shows one camera at the current session frame.

    Emits `offset_edited(camera, offset)` when the operator moves this pane
    alone, by its offset box or by scrubbing its own video-frame slider.
    """

    offset_edited = Signal(int, int)

    def __init__(self, index: int, name: str, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.index = index
        self.name = name
        self._session_frame = 0
        self._pens = {k: pg.mkPen(class_rgb(k), width=2) for k in range(7)}

        self.header = QLabel(name)
        self.header.setObjectName(f"pane-header-{index}")
        self.graphics = pg.GraphicsLayoutWidget()
        self.graphics.setBackground((0, 0, 0))
        self.view = self.graphics.addViewBox(lockAspect=True, invertY=True, enableMenu=False)
        self.image = FrameImage()
        self.image.setPos(-0.5, -0.5)  # pixel centres at whole coordinates, as in detections.csv
        self.view.addItem(self.image)
        self.bones = Segments(pg.mkPen(255, 255, 255, 170, width=1.5))
        self.bones.setZValue(5)
        self.view.addItem(self.bones)
        self.blobs = Circles()  # hollow, 3 px outside each ball's outline
        self.blobs.setZValue(10)
        self.view.addItem(self.blobs)
        font = QFont()
        font.setPointSize(8)
        self.labels = Labels(font)
        self.labels.setZValue(20)
        self.view.addItem(self.labels)
        self.no_image = pg.TextItem("no image at this session frame", color=(200, 200, 200), anchor=(0.5, 0.5))
        self.no_image.hide()
        self.view.addItem(self.no_image)

        self.offset = QSpinBox()
        self.offset.setRange(-100000, 100000)
        self.offset.setToolTip("video frame shown at session frame 0")
        self.offset.setObjectName(f"offset-{index}")
        self.scrub = QSlider(Qt.Orientation.Horizontal)
        self.scrub.setToolTip("scrub this camera alone (changes its offset)")
        self.scrub.setObjectName(f"scrub-{index}")
        controls = QHBoxLayout()
        controls.addWidget(QLabel("offset"))
        controls.addWidget(self.offset)
        controls.addWidget(self.scrub, 1)
        layout = QVBoxLayout(self)
        layout.setContentsMargins(2, 2, 2, 2)
        layout.addWidget(self.header)
        layout.addWidget(self.graphics, 1)
        layout.addLayout(controls)
        self.offset.valueChanged.connect(self._on_offset_box)
        self.scrub.valueChanged.connect(self._on_scrub)

    def set_video(self, frame_count: int, size: tuple[int, int]) -> None:
        """A new recording: frame range of the scrub slider and the view's extent."""
        self.scrub.blockSignals(True)
        self.scrub.setRange(0, max(frame_count - 1, 0))
        self.scrub.blockSignals(False)
        self._frame_count = frame_count
        self.view.setRange(xRange=(-0.5, size[0] - 0.5), yRange=(-0.5, size[1] - 0.5), padding=0)
        self.no_image.setPos(size[0] / 2, size[1] / 2)

    def set_position(self, session_frame: int, offset: int) -> None:
        """Follow the session: show its frame number and this camera's offset in the controls."""
        self._session_frame = session_frame
        for widget, value in ((self.offset, offset), (self.scrub, session_frame + offset)):
            widget.blockSignals(True)
            widget.setValue(value)
            widget.blockSignals(False)
        video_frame = session_frame + offset
        total = getattr(self, "_frame_count", 0)
        self.header.setText(f"<b>{self.name}</b> &nbsp; video frame {video_frame} / {max(total - 1, 0)}")

    def show_preview(
        self, preview: CameraPreview, camera: Camera, joints: np.ndarray,
        show_blobs: bool, segmentation: bool, skeleton: bool,
    ) -> None:
        """Draw a camera's analysed frame with the chosen overlays."""
        if preview.image is None:
            self.image.clear()
            self.no_image.show()
        else:
            self.no_image.hide()
            if segmentation and preview.segmentation is not None:
                self.image.set_bgra(SEGMENTATION_BGRA[preview.segmentation])
            else:
                self.image.set_bgra(preview.bgra if preview.bgra is not None else bgra_of(preview.image))
        blobs = preview.blobs
        if show_blobs and len(blobs):
            self.blobs.set_data(blobs.centres[:, 0], blobs.centres[:, 1],
                                pens=[self._pens[c] for c in blobs.colours.tolist()], radii=blobs.radii + 3)
        else:
            self.blobs.set_data([], [], pens=[])
        shown = np.nonzero((preview.labels >= 0) & show_blobs)[0]
        named = preview.labels[shown]
        texts = [JOINTS[j] for j in shown.tolist()]
        # Labels keep their size on screen whatever the zoom: their size in image units at the view's scale.
        sizes = np.array([self.labels.size(t) for t in texts]).reshape(-1, 2)
        pixel_w, pixel_h = self.view.viewPixelSize()
        width, height = sizes.max(axis=0) + 2 if len(sizes) else (0.0, 0.0)  # 2 px of air
        placed = place_labels(blobs.centres[named], blobs.radii[named], width * pixel_w, height * pixel_h)
        self.labels.set_data(placed[:, 0], placed[:, 1], texts,
                             [self._pens[c] for c in blobs.colours[named].tolist()])  # a text takes its pen's colour
        if skeleton and preview.image is not None:
            known = np.all(np.isfinite(joints), axis=1)
            pixels = np.full((len(joints), 2), np.nan)
            if known.any():
                pixels[known] = camera.project(joints[known])
            ends = pixels[BONE_INDEX]  # (B, 2, 2)
            ok = np.all(np.isfinite(ends), axis=(1, 2))
            xy = ends[ok].reshape(-1, 2)
            self.bones.set_data(xy[:, 0], xy[:, 1])
        else:
            self.bones.set_data([], [])

    def _on_offset_box(self, value: int) -> None:
        self.offset_edited.emit(self.index, value)

    def _on_scrub(self, video_frame: int) -> None:
        self.offset_edited.emit(self.index, video_frame - self._session_frame)
