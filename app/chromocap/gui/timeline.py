"""The shared timeline: slider, play/pause, single steps, playback speed."""

from __future__ import annotations

import time

from PySide6.QtCore import Qt, QTimer
from PySide6.QtWidgets import QComboBox, QHBoxLayout, QLabel, QSlider, QSpinBox, QToolButton, QWidget

from chromocap.gui.session_model import SessionModel

SPEEDS = (0.25, 0.5, 1.0, 2.0, 4.0)


class Timeline(QWidget):
    """Moves the session frame; plays at the session's frame rate times the chosen speed."""

    def __init__(self, model: SessionModel, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.model = model
        self.timer = QTimer(self)
        self.timer.setTimerType(Qt.TimerType.PreciseTimer)
        self.timer.timeout.connect(self._on_tick)
        self._clock_start = (0.0, 0)  # (wall time, frame) playback started from
        self._played_to = 0  # the frame playback last showed

        def button(text: str, tip: str, slot) -> QToolButton:
            b = QToolButton()
            b.setText(text)
            b.setToolTip(tip)
            b.clicked.connect(slot)
            return b

        self.first = button("|◀", "first frame (Home)", self.go_first)
        self.back = button("◀", "previous frame (Left)", lambda: self.step(-1))
        self.play = button("Play", "play / pause (Space)", self.toggle_play)
        self.play.setObjectName("play")
        self.forward = button("▶", "next frame (Right)", lambda: self.step(1))
        self.last = button("▶|", "last frame (End)", self.go_last)
        self.slider = QSlider(Qt.Orientation.Horizontal)
        self.slider.setObjectName("timeline")
        self.spin = QSpinBox()
        self.total = QLabel("/ 0")
        self.speed = QComboBox()
        for s in SPEEDS:
            self.speed.addItem(f"{s:g}×", s)
        self.speed.setCurrentIndex(SPEEDS.index(1.0))
        self.speed.setToolTip("playback speed")
        layout = QHBoxLayout(self)
        layout.setContentsMargins(4, 0, 4, 0)
        for w in (self.first, self.back, self.play, self.forward, self.last):
            layout.addWidget(w)
        layout.addWidget(self.slider, 1)
        layout.addWidget(QLabel("frame"))
        layout.addWidget(self.spin)
        layout.addWidget(self.total)
        layout.addWidget(self.speed)
        self.slider.valueChanged.connect(model.set_frame)
        self.spin.valueChanged.connect(model.set_frame)
        self.speed.currentIndexChanged.connect(self._on_speed)
        model.session_changed.connect(self._on_session)
        model.offsets_changed.connect(self._on_session)
        model.frame_changed.connect(self._on_frame)

    @property
    def playing(self) -> bool:
        return self.timer.isActive()

    def toggle_play(self) -> None:
        if self.playing:
            self.timer.stop()
        else:
            if self.model.frame >= self.model.frame_count - 1:
                self.model.set_frame(0)
            self._on_speed()
            self._clock_start = (time.monotonic(), self.model.frame)
            self._played_to = self.model.frame
            self.timer.start()
        self.play.setText("Pause" if self.playing else "Play")

    def step(self, frames: int) -> None:
        self.model.set_frame(self.model.frame + frames)

    def go_first(self) -> None:
        self.model.set_frame(0)

    def go_last(self) -> None:
        self.model.set_frame(self.model.frame_count - 1)

    def _on_tick(self) -> None:
        """Play on the wall clock: a late tick (a busy machine) skips to the frame that is due, so that
        playback at 1x takes as long as the take did."""
        if self.model.frame >= self.model.frame_count - 1:
            self.toggle_play()
            return
        if self.model.frame != self._played_to:  # moved by hand while playing: play on from there
            self._clock_start = (time.monotonic(), self.model.frame)
        started, first = self._clock_start
        due = first + int((time.monotonic() - started) * self._rate())
        self._played_to = min(max(due, self.model.frame + 1), self.model.frame_count - 1)
        self.model.set_frame(self._played_to)

    def _rate(self) -> float:
        """Session frames per second of wall time at the chosen speed."""
        fps = self.model.session.fps if self.model.session is not None else 30.0
        return fps * self.speed.currentData()

    def _on_speed(self) -> None:
        self.timer.setInterval(max(1, int(round(1000.0 / self._rate()))))
        if self.playing:
            self._clock_start = (time.monotonic(), self.model.frame)
            self._played_to = self.model.frame

    def _on_session(self) -> None:
        last = max(self.model.frame_count - 1, 0)
        for w in (self.slider, self.spin):
            w.blockSignals(True)
            w.setRange(0, last)
            w.blockSignals(False)
        self.total.setText(f"/ {last}")
        self._on_frame(self.model.frame)

    def _on_frame(self, frame: int) -> None:
        for w in (self.slider, self.spin):
            w.blockSignals(True)
            w.setValue(frame)
            w.blockSignals(False)
