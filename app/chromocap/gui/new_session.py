"""New session: pick the recordings, a calibration (or a preset rig) and a marker set."""

from __future__ import annotations

from pathlib import Path

from PySide6.QtCore import Signal
from PySide6.QtWidgets import (
    QButtonGroup,
    QDialog,
    QDialogButtonBox,
    QDoubleSpinBox,
    QFileDialog,
    QFormLayout,
    QHBoxLayout,
    QLabel,
    QLineEdit,
    QListWidget,
    QPushButton,
    QRadioButton,
    QVBoxLayout,
    QWidget,
)

from chromocap.errors import ChromocapError
from chromocap.session.new import CalibrationChoice, create_session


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
        browse = QPushButton("Browse…")
        browse.clicked.connect(self._choose_folder)
        folder_row = QHBoxLayout()
        folder_row.addWidget(self.folder, 1)
        folder_row.addWidget(browse)

        self.videos = QListWidget()
        add_files = QPushButton("Add videos…")
        add_files.clicked.connect(self._add_videos)
        add_folder = QPushButton("Add image folder…")
        add_folder.clicked.connect(self._add_image_folder)
        remove = QPushButton("Remove")
        remove.clicked.connect(lambda: [self.videos.takeItem(self.videos.row(i)) for i in self.videos.selectedItems()])
        video_buttons = QHBoxLayout()
        for b in (add_files, add_folder, remove):
            video_buttons.addWidget(b)

        self.calibration_file = QRadioButton("calibration.toml file:")
        self.calibration_path = QLineEdit()
        pick_calibration = QPushButton("Browse…")
        pick_calibration.clicked.connect(self._choose_calibration)
        self.thesis_rig = QRadioButton("thesis layout (3 cameras, 120° apart, 3 m, 1.2 m high, 808 px lens)")
        self.demo_rig = QRadioButton("thesis layout with a wide 560 px lens aimed slightly down")
        self.thesis_rig.setChecked(True)
        group = QButtonGroup(self)
        for b in (self.calibration_file, self.thesis_rig, self.demo_rig):
            group.addButton(b)
        calibration_row = QHBoxLayout()
        calibration_row.addWidget(self.calibration_file)
        calibration_row.addWidget(self.calibration_path, 1)
        calibration_row.addWidget(pick_calibration)

        self.markers_path = QLineEdit()
        self.markers_path.setPlaceholderText("default: each colour on an arm joint and the leg joint below it")
        pick_markers = QPushButton("From session.toml…")
        pick_markers.clicked.connect(self._choose_markers)
        markers_row = QHBoxLayout()
        markers_row.addWidget(self.markers_path, 1)
        markers_row.addWidget(pick_markers)

        self.problem = QLabel("")
        self.problem.setStyleSheet("color: #d33")
        self.problem.setWordWrap(True)
        buttons = QDialogButtonBox(QDialogButtonBox.StandardButton.Ok | QDialogButtonBox.StandardButton.Cancel)
        buttons.accepted.connect(self._create)
        buttons.rejected.connect(self.reject)

        form = QFormLayout()
        form.addRow("session folder", folder_row)
        form.addRow("name", self.name)
        form.addRow("frame rate", self.fps)
        form.addRow("recordings (camera order)", self.videos)
        form.addRow("", video_buttons)
        form.addRow("cameras", calibration_row)
        form.addRow("", self.thesis_rig)
        form.addRow("", self.demo_rig)
        form.addRow("marker colours", markers_row)
        layout = QVBoxLayout(self)
        layout.addLayout(form)
        layout.addWidget(self.problem)
        layout.addWidget(buttons)

    def _choose_folder(self) -> None:
        folder = QFileDialog.getExistingDirectory(self, "Session folder")
        if folder:
            self.folder.setText(folder)

    def _add_videos(self) -> None:
        files, _ = QFileDialog.getOpenFileNames(
            self, "Videos, one per camera", "", "Videos (*.avi *.mp4 *.mov *.mkv);;All files (*)",
        )
        self.videos.addItems(files)

    def _add_image_folder(self) -> None:
        folder = QFileDialog.getExistingDirectory(self, "A folder of numbered images")
        if folder:
            self.videos.addItem(folder)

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
            return CalibrationChoice("file", Path(self.calibration_path.text()))
        return CalibrationChoice("thesis" if self.thesis_rig.isChecked() else "wide")

    def _create(self) -> None:
        if not self.folder.text().strip():
            self.problem.setText("Choose a session folder.")
            return
        try:
            session = create_session(
                Path(self.folder.text()), self.name.text().strip() or "capture", self.fps.value(),
                [Path(self.videos.item(i).text()) for i in range(self.videos.count())], self.choice(),
                Path(self.markers_path.text()) if self.markers_path.text().strip() else None,
            )
        except ChromocapError as exc:
            self.problem.setText(str(exc))
            return
        self.accept()
        self.created.emit(str(session.folder))
