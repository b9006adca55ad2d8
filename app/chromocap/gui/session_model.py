"""The open session as the GUI edits it: current frame, offsets, detection settings, result."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from PySide6.QtCore import QObject, Signal

from chromocap.core.camera import Camera
from chromocap.core.colour import DetectionSettings
from chromocap.core.corrections import LabelCorrection
from chromocap.session.processing import ProcessResult
from chromocap.session.session import Session


class SessionModel(QObject):
    """Views observe this; only it changes the session being reviewed."""

    session_changed = Signal()
    frame_changed = Signal(int)
    offsets_changed = Signal()
    detection_changed = Signal()
    result_changed = Signal()
    corrections_changed = Signal()
    dirty_changed = Signal(bool)

    def __init__(self) -> None:
        super().__init__()
        self.session: Session | None = None
        self.cameras: list[Camera] = []
        self.frame_counts: list[int] = []
        self.frame = 0
        self.offsets: tuple[int, ...] = ()
        self.detection = DetectionSettings()
        self.result: ProcessResult | None = None
        self.corrections: tuple[LabelCorrection, ...] = ()
        self.dirty = False

    def load(self, session: Session, cameras: list[Camera], frame_counts: list[int]) -> None:
        """Show another session (already checked: calibration and videos open)."""
        self.session = session
        self.cameras = cameras
        self.frame_counts = list(frame_counts)
        self.offsets = session.offsets
        self.detection = session.detection
        self.corrections = session.corrections
        self.result = None
        self.frame = self.first_full_frame()
        self._set_dirty(False)
        self.session_changed.emit()
        self.frame_changed.emit(self.frame)

    def first_full_frame(self) -> int:
        """The first session frame where every camera has an image (0 when there is none)."""
        start = max(0, max(-o for o in self.offsets))
        end = min(n - o for n, o in zip(self.frame_counts, self.offsets, strict=True))
        return start if start < end else 0

    @property
    def frame_count(self) -> int:
        """Session frames: up to the last frame any camera has an image for."""
        if not self.frame_counts:
            return 0
        return max(1, max(n - o for n, o in zip(self.frame_counts, self.offsets, strict=True)))

    @property
    def folder(self) -> Path | None:
        return self.session.folder if self.session is not None else None

    def set_frame(self, frame: int) -> None:
        frame = max(0, min(int(frame), self.frame_count - 1))
        if frame != self.frame:
            self.frame = frame
            self.frame_changed.emit(frame)

    def set_offset(self, camera: int, offset: int) -> None:
        if self.offsets and self.offsets[camera] != offset:
            offsets = list(self.offsets)
            offsets[camera] = int(offset)
            self.set_offsets(tuple(offsets))

    def set_offsets(self, offsets: tuple[int, ...]) -> None:
        if offsets != self.offsets:
            self.offsets = tuple(int(o) for o in offsets)
            self.result = None  # a processed take no longer matches
            self._set_dirty(True)
            self.offsets_changed.emit()
            self.result_changed.emit()

    def set_detection(self, detection: DetectionSettings) -> None:
        if detection != self.detection:
            self.detection = detection
            self._set_dirty(True)
            self.detection_changed.emit()

    def add_correction(self, correction: LabelCorrection) -> None:
        """Keep a label correction; it takes effect the next time the session is processed."""
        self.corrections = (*self.corrections, correction)
        self._set_dirty(True)
        self.corrections_changed.emit()

    def remove_correction(self, index: int) -> None:
        self.corrections = self.corrections[:index] + self.corrections[index + 1:]
        self._set_dirty(True)
        self.corrections_changed.emit()

    def set_result(self, result: ProcessResult | None) -> None:
        self.result = result
        self.result_changed.emit()

    def edited_session(self) -> Session:
        """The session with the offsets and detection settings as edited here."""
        if self.session is None:
            raise RuntimeError("no session is open")
        return replace(self.session.with_offsets(self.offsets), detection=self.detection,
                       corrections=self.corrections)

    def save(self, backup: bool = False) -> Path | None:
        """Write session.toml; with `backup`, keep the previous file. Returns the backup path."""
        session = self.edited_session()
        kept = session.save(backup=backup)
        self.session = session
        self._set_dirty(False)
        return kept

    def _set_dirty(self, dirty: bool) -> None:
        if dirty != self.dirty:
            self.dirty = dirty
            self.dirty_changed.emit(dirty)
