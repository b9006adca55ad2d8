"""New session: pick the recordings, a calibration (or describe the ring of cameras) and a marker set."""

from __future__ import annotations

from pathlib import Path

from PySide6.QtCore import Signal
from PySide6.QtWidgets import (
    QButtonGroup,
    QComboBox,
    QDialog,
    QDialogButtonBox,
    QDoubleSpinBox,
    QFileDialog,
    QFormLayout,
    QGroupBox,
    QHBoxLayout,
    QLabel,
    QLineEdit,
    QListWidget,
    QMessageBox,
    QPushButton,
    QRadioButton,
    QVBoxLayout,
    QWidget,
)

from chromocap.core.camera import PRESET_RIGS, RingRig
from chromocap.errors import ChromocapError
from chromocap.session.new import CalibrationChoice, create_session, holds_session, recording_fps

PRESET_LABELS = {
    "thesis": "thesis layout (3 m, 1.2 m high, level, 808 px lens at 640 px)",
    "wide": "thesis layout with a wide 560 px lens aimed slightly down",
}


def _spin(low: float, high: float, value: float, suffix: str, decimals: int = 0) -> QDoubleSpinBox:
    box = QDoubleSpinBox()
    box.setRange(low, high)
    box.setDecimals(decimals)
    box.setValue(value)
    box.setSuffix(suffix)
    return box


class RigForm(QGroupBox):
    """A ring of cameras measured with a tape: radius, lens and aim heights, focal length, azimuth."""

    def __init__(self, parent: QWidget | None = None) -> None:
        super().__init__("a ring of cameras measured by hand", parent)
        self.preset = QComboBox()
        for key, text in PRESET_LABELS.items():
            self.preset.addItem(text, key)
        self.radius = _spin(100, 50000, 3000, " mm")
        self.height = _spin(0, 10000, 1200, " mm")
        self.aim = _spin(0, 10000, 1200, " mm")
        self.focal_px = _spin(10, 100000, 808, " px", 1)
        self.width_px = _spin(16, 20000, 640, " px")
        self.lens_mm = _spin(0.1, 2000, 4.0, " mm", 2)
        self.sensor_mm = _spin(0.1, 100, 4.8, " mm", 2)
        from_lens = QPushButton("from lens and sensor")
        from_lens.setToolTip("focal length in px = lens mm / sensor width mm x image width px")
        from_lens.clicked.connect(self._focal_from_lens)
        self.azimuth = _spin(-360, 360, 0, "°", 1)
        focal_row = QHBoxLayout()
        focal_row.addWidget(self.focal_px)
        focal_row.addWidget(QLabel("at an image width of"))
        focal_row.addWidget(self.width_px)
        lens_row = QHBoxLayout()
        lens_row.addWidget(QLabel("lens"))
        lens_row.addWidget(self.lens_mm)
        lens_row.addWidget(QLabel("sensor width"))
        lens_row.addWidget(self.sensor_mm)
        lens_row.addWidget(from_lens)
        form = QFormLayout(self)
        form.addRow("fill in from", self.preset)
        form.addRow("distance from the centre", self.radius)
        form.addRow("lens height", self.height)
        form.addRow("aimed at height (centre)", self.aim)
        form.addRow("focal length", focal_row)
        form.addRow("", lens_row)
        form.addRow("azimuth of camera 1 (0° = +X)", self.azimuth)
        self.preset.currentIndexChanged.connect(self._on_preset)
        self._on_preset()

    def _on_preset(self) -> None:
        rig = PRESET_RIGS[self.preset.currentData()]
        for box, value in ((self.radius, rig.radius_mm), (self.height, rig.height_mm), (self.aim, rig.aim_height_mm),
                           (self.focal_px, rig.focal_px), (self.width_px, rig.width_px),
                           (self.azimuth, rig.first_angle_deg)):
            box.setValue(value)

    def _focal_from_lens(self) -> None:
        self.focal_px.setValue(RingRig.focal_from_lens(self.lens_mm.value(), self.sensor_mm.value(),
                                                       int(self.width_px.value())))

    def rig(self, count: int) -> RingRig:
        """The rig the fields describe, with `count` cameras."""
        return RingRig(count=max(count, 2), radius_mm=self.radius.value(), height_mm=self.height.value(),
                       aim_height_mm=self.aim.value(), focal_px=self.focal_px.value(),
                       first_angle_deg=self.azimuth.value(), width_px=int(self.width_px.value()))


class NewSessionDialog(QDialog):
    """Collects what a session needs and writes it; emits `created(folder)`."""

    created = Signal(str)

    def __init__(self, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.setWindowTitle("New session")
        self.folder = QLineEdit()
        self.name = QLineEdit("capture")
        self.fps = QDoubleSpinBox()
        self.fps.setRange(1, 1000)
        self.fps.setValue(30)
        self.fps.setToolTip("read from the first video when it says; check it for image folders")
        self.browse_folder = QPushButton("Browse…")
        self.browse_folder.clicked.connect(self._choose_folder)
        folder_row = QHBoxLayout()
        folder_row.addWidget(self.folder, 1)
        folder_row.addWidget(self.browse_folder)

        self.videos = QListWidget()
        self.add_files = QPushButton("Add videos…")
        self.add_files.clicked.connect(self._add_videos)
        self.add_folder = QPushButton("Add image folder…")
        self.add_folder.clicked.connect(self._add_image_folder)
        self.remove = QPushButton("Remove")
        self.remove.clicked.connect(self._remove_selected)
        video_buttons = QHBoxLayout()
        for b in (self.add_files, self.add_folder, self.remove):
            video_buttons.addWidget(b)

        self.calibration_file = QRadioButton("calibration.toml file:")
        self.calibration_path = QLineEdit()
        self.pick_calibration = QPushButton("Browse…")
        self.pick_calibration.clicked.connect(self._choose_calibration)
        self.measured_rig = QRadioButton("no calibration yet: describe the ring of cameras")
        self.measured_rig.setChecked(True)
        self.rig_form = RigForm()
        group = QButtonGroup(self)
        for b in (self.calibration_file, self.measured_rig):
            group.addButton(b)
        self.measured_rig.toggled.connect(self.rig_form.setEnabled)
        calibration_row = QHBoxLayout()
        calibration_row.addWidget(self.calibration_file)
        calibration_row.addWidget(self.calibration_path, 1)
        calibration_row.addWidget(self.pick_calibration)

        self.markers_path = QLineEdit()
        self.markers_path.setPlaceholderText("default: each colour on an arm joint and the leg joint below it")
        self.pick_markers = QPushButton("From session.toml…")
        self.pick_markers.clicked.connect(self._choose_markers)
        markers_row = QHBoxLayout()
        markers_row.addWidget(self.markers_path, 1)
        markers_row.addWidget(self.pick_markers)

        self.problem = QLabel("")
        self.problem.setStyleSheet("color: #d33")
        self.problem.setWordWrap(True)
        self.buttons = QDialogButtonBox(QDialogButtonBox.StandardButton.Ok | QDialogButtonBox.StandardButton.Cancel)
        self.buttons.accepted.connect(self._create)
        self.buttons.rejected.connect(self.reject)

        form = QFormLayout()
        form.addRow("session folder", folder_row)
        form.addRow("name", self.name)
        form.addRow("frame rate", self.fps)
        form.addRow("recordings (camera order)", self.videos)
        form.addRow("", video_buttons)
        form.addRow("cameras", calibration_row)
        form.addRow("", self.measured_rig)
        form.addRow("", self.rig_form)
        form.addRow("marker colours", markers_row)
        layout = QVBoxLayout(self)
        layout.addLayout(form)
        layout.addWidget(self.problem)
        layout.addWidget(self.buttons)

    def _choose_folder(self) -> None:
        folder = QFileDialog.getExistingDirectory(self, "Session folder")
        if folder:
            self.folder.setText(folder)

    def add_recordings(self, paths: list[str]) -> None:
        """Append recordings; the first one's frame rate fills in the frame rate."""
        first = self.videos.count() == 0
        self.videos.addItems(paths)
        if first and paths:
            try:
                fps = recording_fps(Path(paths[0]))
            except ChromocapError as exc:
                self.problem.setText(str(exc))
                return
            if fps is not None:
                self.fps.setValue(fps)

    def _add_videos(self) -> None:
        files, _ = QFileDialog.getOpenFileNames(
            self, "Videos, one per camera", "", "Videos (*.avi *.mp4 *.mov *.mkv);;All files (*)",
        )
        self.add_recordings(files)

    def _add_image_folder(self) -> None:
        folder = QFileDialog.getExistingDirectory(self, "A folder of numbered images")
        if folder:
            self.add_recordings([folder])

    def _remove_selected(self) -> None:
        for item in self.videos.selectedItems():
            self.videos.takeItem(self.videos.row(item))

    def _choose_calibration(self) -> None:
        path, _ = QFileDialog.getOpenFileName(self, "calibration.toml", "", "TOML (*.toml)")
        if path:
            self.calibration_path.setText(path)
            self.calibration_file.setChecked(True)

    def _choose_markers(self) -> None:
        path, _ = QFileDialog.getOpenFileName(self, "A session.toml with the [markers] to use", "", "TOML (*.toml)")
        if path:
            self.markers_path.setText(path)

    def choice(self) -> CalibrationChoice:
        if self.calibration_file.isChecked():
            return CalibrationChoice(path=Path(self.calibration_path.text()))
        return CalibrationChoice(rig=self.rig_form.rig(self.videos.count()))

    def _create(self) -> None:
        if not self.folder.text().strip():
            self.problem.setText("Choose a session folder.")
            return
        folder = Path(self.folder.text())
        if holds_session(folder):
            buttons = QMessageBox.StandardButton
            answer = QMessageBox.question(
                self, "A session is already here",
                f"{folder} already holds a session. Replace its session.toml and calibration.toml? "
                "The previous files are kept as .bak.", buttons.Yes | buttons.Cancel, buttons.Cancel)
            if answer != buttons.Yes:
                return
        try:
            session = create_session(
                folder, self.name.text().strip() or "capture", self.fps.value(),
                [Path(self.videos.item(i).text()) for i in range(self.videos.count())], self.choice(),
                Path(self.markers_path.text()) if self.markers_path.text().strip() else None,
            )
        except (ChromocapError, ValueError) as exc:
            self.problem.setText(str(exc))
            return
        self.accept()
        self.created.emit(str(session.folder))
