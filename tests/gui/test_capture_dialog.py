"""The window's capture mode with simulated cameras: Record, live panes, a dying camera, Stop, review."""

from __future__ import annotations

from PySide6.QtCore import Qt

from chromocap.session.video import VideoSource, read_timestamps, timestamps_path
from tests.gui.test_main_window import CTRL, LEFT_BUTTON


def open_capture(window, qtbot, folder, sources):
    from chromocap.gui.capture_dialog import CaptureDialog

    qtbot.keyClick(window, Qt.Key.Key_R, CTRL)
    (dialog,) = [d for d in window.findChildren(CaptureDialog) if d.isVisible()]
    dialog.folder.setText(str(folder))
    dialog.sources.setPlainText("\n".join(sources))
    return dialog


def test_record_watch_stop_and_review(window, qtbot, tmp_path):
    folder = tmp_path / "take"
    dialog = open_capture(window, qtbot, folder, ["sim:1", "sim:2?drop=0.05", "sim:3?die=1.5"])
    qtbot.mouseClick(dialog.record, LEFT_BUTTON)
    qtbot.waitUntil(lambda: dialog.record.text() == "Stop", timeout=120000)  # sim footage rendered on first use
    assert not dialog.close_button.isEnabled() and len(dialog.panes) == 3
    qtbot.waitUntil(lambda: all(not p.image.pixmap().isNull() for p in dialog.panes), timeout=5000)
    qtbot.waitUntil(lambda: "STOPPED delivering" in dialog.panes[2].state.text(), timeout=6000)
    assert "fps" in dialog.panes[0].state.text() and "dropped" in dialog.panes[1].state.text()
    qtbot.wait(500)
    with qtbot.waitSignal(window.frame_shown, timeout=30000):
        qtbot.mouseClick(dialog.record, LEFT_BUTTON)  # Stop
    assert window.model.folder == folder and len(window.model.session.cameras) == 3
    assert not dialog.isVisible() and "captured" in window.status_label.text()
    assert "STOPPED delivering" in window.last_message  # the operator is told which camera stopped
    for name in ("cam1", "cam2", "cam3"):
        with VideoSource(folder / f"{name}.avi") as video:
            decoded = sum(1 for _ in video.frames())
        assert decoded == len(read_timestamps(timestamps_path(folder / f"{name}.avi"))) > 10


def test_a_source_that_cannot_be_opened_is_named_and_nothing_recorded(window, qtbot, tmp_path):
    folder = tmp_path / "never"
    dialog = open_capture(window, qtbot, folder, ["sim:1", str(tmp_path / "no-such.avi")])
    qtbot.mouseClick(dialog.record, LEFT_BUTTON)
    qtbot.waitUntil(lambda: "no-such.avi" in dialog.state.text(), timeout=120000)
    assert dialog.record.text() == "Record" and dialog.record.isEnabled() and not folder.exists()
    dialog.sources.setPlainText("")
    qtbot.mouseClick(dialog.record, LEFT_BUTTON)
    assert "add at least one camera" in dialog.state.text()
    qtbot.mouseClick(dialog.close_button, LEFT_BUTTON)
    assert not dialog.isVisible()


def test_browse_picks_the_folder_and_a_bad_frame_size_is_named(window, qtbot, tmp_path, monkeypatch):
    from PySide6.QtWidgets import QFileDialog

    dialog = open_capture(window, qtbot, tmp_path / "x", ["sim:1"])
    monkeypatch.setattr(QFileDialog, "getExistingDirectory", lambda *a, **k: str(tmp_path / "chosen"))
    (browse,) = [b for b in dialog.findChildren(type(dialog.record)) if b.text() == "Browse…"]
    qtbot.mouseClick(browse, LEFT_BUTTON)
    assert dialog.folder.text() == str(tmp_path / "chosen")
    dialog.size.setText("")
    qtbot.keyClicks(dialog.size, "1280x0")
    qtbot.mouseClick(dialog.record, LEFT_BUTTON)
    assert "frame size must be WIDTHxHEIGHT" in dialog.state.text() and dialog.record.text() == "Record"
    assert not (tmp_path / "chosen").exists()
    qtbot.mouseClick(dialog.close_button, LEFT_BUTTON)
