"""Detection settings with live preview, and the overlay toggles."""

from __future__ import annotations

from PySide6.QtCore import Signal
from PySide6.QtWidgets import QCheckBox, QDoubleSpinBox, QFormLayout, QGroupBox, QSpinBox, QVBoxLayout, QWidget

from chromocap.core.colour import DetectionSettings
from chromocap.gui.session_model import SessionModel


class DetectionPanel(QWidget):
    """Edits the model's detection settings; `options_changed` when an overlay toggle flips."""

    options_changed = Signal()

    def __init__(self, model: SessionModel, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.model = model
        self.min_chroma = QSpinBox()
        self.min_chroma.setRange(0, 255)
        self.min_value = QSpinBox()
        self.min_value.setRange(0, 255)
        self.min_area = QDoubleSpinBox()
        self.min_area.setRange(0, 100000)
        self.min_area.setDecimals(1)
        for w, name in ((self.min_chroma, "min_chroma"), (self.min_value, "min_value"), (self.min_area, "min_area")):
            w.setObjectName(name)
            w.valueChanged.connect(self._on_edit)
        gates = QGroupBox("Detection")
        form = QFormLayout(gates)
        form.addRow("min chroma", self.min_chroma)
        form.addRow("min value", self.min_value)
        form.addRow("min area (px at 640×480)", self.min_area)

        self.show_blobs = QCheckBox("blobs and joint labels")
        self.show_blobs.setChecked(True)
        self.segmentation = QCheckBox("six-colour segmentation")
        self.skeleton = QCheckBox("reprojected skeleton")
        self.skeleton.setChecked(True)
        overlays = QGroupBox("Overlays")
        column = QVBoxLayout(overlays)
        for box in (self.show_blobs, self.segmentation, self.skeleton):
            column.addWidget(box)
            box.toggled.connect(self.options_changed)
        layout = QVBoxLayout(self)
        layout.addWidget(gates)
        layout.addWidget(overlays)
        layout.addStretch(1)
        model.session_changed.connect(self._on_session)
        self._on_session()  # show the defaults before any session is open

    def _on_session(self) -> None:
        d = self.model.detection
        for w, v in ((self.min_chroma, d.min_chroma), (self.min_value, d.min_value), (self.min_area, d.min_area)):
            w.blockSignals(True)
            w.setValue(v)
            w.blockSignals(False)

    def _on_edit(self) -> None:
        self.model.set_detection(
            DetectionSettings(self.min_chroma.value(), self.min_value.value(), self.min_area.value())
        )
