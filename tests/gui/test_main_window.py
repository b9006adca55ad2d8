"""The review application, driven as an operator would, offscreen."""

from __future__ import annotations

import time
import tomllib

import numpy as np
import pytest
from PySide6.QtCore import Qt, QTimer
from PySide6.QtWidgets import QFileDialog

from chromocap.core.csm import read_csm
from chromocap.gui.colours import SEGMENTATION_LUT


def wait_for_frame(qtbot, window, frame, timeout=10000):
    """Wait until the window shows session frame `frame`; returns that preview."""
    shown = []

    def check(preview):
        if preview.frame == frame:
            shown.append(preview)

    window.frame_shown.connect(check)
    try:
        qtbot.waitUntil(lambda: bool(shown), timeout=timeout)
    finally:
        window.frame_shown.disconnect(check)
    return shown[-1]


def test_three_panes_with_overlays_and_skeleton(opened):
    window = opened
    assert len(window.panes) == 3
    preview = window._preview
    # At session frame 0 the third camera has not started yet (offset -3).
    assert preview.cameras[2].image is None and window.panes[2].no_image.isVisible()
    for pane, view in zip(window.panes[:2], preview.cameras[:2], strict=True):
        x, _ = pane.blobs.getData()
        assert len(x) == len(view.blobs) > 0
        assert sum(t.isVisible() for t in pane.labels) == int((view.labels >= 0).sum()) > 0
        assert pane.image.image.shape == (480, 640, 3)
        assert not pane.no_image.isVisible()
    assert np.isfinite(preview.joints).all(axis=1).sum() >= 8
    front = window.skeleton.projections[0]
    assert len(front.bones.getData()[0]) > 0


def test_scrub_the_timeline(opened, qtbot):
    window = opened
    window.timeline.slider.setValue(30)
    preview = wait_for_frame(qtbot, window, 30)
    assert [v.video_frame for v in preview.cameras] == [30, 37, 27]
    assert "video frame 37" in window.panes[1].header.text()
    qtbot.keyClick(window, Qt.Key.Key_Right)
    assert window.model.frame == 31
    qtbot.keyClick(window, Qt.Key.Key_End)
    assert window.model.frame == window.model.frame_count - 1
    qtbot.keyClick(window, Qt.Key.Key_Home)
    assert window.model.frame == 0


def test_play_and_pause(opened, qtbot):
    window = opened
    qtbot.keyClick(window, Qt.Key.Key_Space)
    assert window.timeline.playing
    qtbot.waitUntil(lambda: window.model.frame >= 3, timeout=5000)
    qtbot.keyClick(window, Qt.Key.Key_Space)
    assert not window.timeline.playing


def test_changing_an_offset_updates_the_pane_at_once(opened, qtbot):
    window = opened
    window.panes[2].offset.setValue(5)
    preview = wait_for_frame(qtbot, window, 0)
    assert window.model.offsets == (0, 7, 5)
    assert preview.cameras[2].video_frame == 5
    assert "video frame 5" in window.panes[2].header.text()
    # Scrubbing one pane alone moves only that camera.
    window.panes[0].scrub.setValue(4)
    assert window.model.offsets == (4, 7, 5)


def test_sync_here_saves_the_offsets_with_a_backup(opened, qtbot, session_copy):
    window = opened
    window.model.set_frame(10)
    window.panes[1].scrub.setValue(20)  # this camera shows the clap at its frame 20
    assert window.model.offsets[1] == 10
    qtbot.mouseClick(window.sync_button, Qt.MouseButton.LeftButton)
    saved = tomllib.loads((session_copy / "session.toml").read_text())
    assert [c["offset"] for c in saved["cameras"]] == [0, 10, -3]
    backup = tomllib.loads((session_copy / "session.toml.bak").read_text())
    assert [c["offset"] for c in backup["cameras"]] == [0, 7, -3]
    assert "synced" in window.status_label.text()
    assert not window.model.dirty


def test_detection_settings_preview_live_and_are_saved(opened, qtbot, session_copy):
    window = opened
    with qtbot.waitSignal(window.frame_shown, timeout=10000) as blocker:
        window.detection_panel.min_value.setValue(255)
    assert all(len(v.blobs) == 0 for v in blocker.args[0].cameras)
    assert window.model.dirty
    window.save_session()
    saved = tomllib.loads((session_copy / "session.toml").read_text())
    assert saved["detection"]["min_value"] == 255


def test_segmentation_view(opened, qtbot):
    window = opened
    with qtbot.waitSignal(window.frame_shown, timeout=10000):
        window.detection_panel.segmentation.setChecked(True)
    shown = window.panes[0].image.image.reshape(-1, 3)
    colours = {tuple(c) for c in np.unique(shown, axis=0)}
    assert colours <= {tuple(c) for c in SEGMENTATION_LUT}
    assert len(colours) >= 4


def test_process_with_progress_keeps_the_gui_responsive(opened, qtbot, session_copy):
    window = opened
    gaps = []
    last = [time.perf_counter()]

    def beat():
        now = time.perf_counter()
        gaps.append(now - last[0])
        last[0] = now

    timer = QTimer()
    timer.timeout.connect(beat)
    timer.start(10)
    progress_seen = []
    window.process_worker.progressed.connect(lambda d, t: progress_seen.append((d, t)))
    with qtbot.waitSignal(window.processing_done, timeout=120000) as blocker:
        window.process_action.trigger()
        assert window.progress.isVisible()
    timer.stop()
    result = blocker.args[0]
    assert result is not None
    assert progress_seen and progress_seen[-1][0] == progress_seen[-1][1]
    assert max(gaps[1:]) <= 0.1, f"event loop stalled for {max(gaps) * 1000:.0f} ms"
    assert (session_copy / "out" / "capture.csm").exists()
    assert not window.progress.isVisible()
    assert "triangulated" in window.status_label.text()


def test_cancel_processing(opened, qtbot, session_copy):
    window = opened
    with qtbot.waitSignal(window.processing_done, timeout=60000) as blocker:
        window.process_action.trigger()
        window.cancel_action.trigger()
    assert blocker.args[0] is None
    assert "cancelled" in window.status_label.text()
    assert not (session_copy / "out").exists()
    assert window.process_action.isEnabled()


def test_export_csm(opened, qtbot, tmp_path, monkeypatch):
    window = opened
    target = tmp_path / "take.csm"
    monkeypatch.setattr(QFileDialog, "getSaveFileName", lambda *a, **k: (str(target), ""))
    window.export()
    assert "Process the session first" in window.last_message
    with qtbot.waitSignal(window.processing_done, timeout=120000):
        window.process_action.trigger()
    assert window.export() == target
    motion = read_csm(target)
    assert len(motion.markers) == 30 and len(motion.frames) == window.model.frame_count
    assert str(target) in window.last_message


def test_missing_video_is_a_dialog_not_a_crash(window, session_copy, qtbot):
    (session_copy / "cam2.avi").unlink()
    assert not window.open_session(session_copy)
    assert "cam2.avi" in window.last_message and "not found" in window.last_message
    assert window.dialogs and window.dialogs[-1].isVisible()
    assert not window.process_action.isEnabled()


def test_recent_sessions_and_window_layout_are_remembered(opened, settings, session_copy):
    window = opened
    assert settings.value("recent_sessions") in (str(session_copy), [str(session_copy)])
    assert [a.text() for a in window.recent.actions()] == [str(session_copy)]
    window.close()
    assert settings.value("window/geometry") is not None
    assert settings.value("window/state") is not None


@pytest.mark.parametrize("kind", ["thesis", "wide"])
def test_new_session_from_recordings(window, demo_session, tmp_path, qtbot, kind):
    from chromocap.gui.new_session import NewSessionDialog

    dialog = NewSessionDialog(window)
    qtbot.addWidget(dialog)
    dialog.folder.setText(str(tmp_path / "new"))
    for c in ("cam1", "cam2", "cam3"):
        dialog.videos.addItem(str(demo_session.folder / f"{c}.avi"))
    (dialog.thesis_rig if kind == "thesis" else dialog.demo_rig).setChecked(True)
    with qtbot.waitSignal(dialog.created, timeout=5000):
        dialog._create()
    assert window.open_session(tmp_path / "new")
    assert window.model.session.cameras[0].video.endswith("cam1.avi")


def test_trajectory_view_and_a_correction_honoured_on_reprocessing(opened, qtbot, session_copy):
    window = opened
    panel = window.trajectory
    with qtbot.waitSignal(window.processing_done, timeout=120000):
        window.process_action.trigger()
    panel.joint.setCurrentText("LELB")
    x, y = panel.curves[2].getData()
    assert len(x) == window.model.frame_count and np.isfinite(y).sum() > 0.9 * len(y)
    # The operator swaps LELB and LKNE in cam1 for frames 5-9 ...
    panel.camera.setCurrentText("cam1")
    panel.action.setCurrentIndex(panel.action.findData("swap"))
    panel.other.setCurrentText("LKNE")
    panel.first.setValue(5)
    panel.last.setValue(9)
    qtbot.mouseClick(panel.apply, Qt.MouseButton.LeftButton)
    assert [c.describe() for c in window.model.corrections] == ["cam1, frames 5-9: swap LELB and LKNE"]
    assert window.model.dirty
    # ... and processing again honours it (and saves it with the session).
    with qtbot.waitSignal(window.processing_done, timeout=120000) as blocker:
        window.process_action.trigger()
    saved = tomllib.loads((session_copy / "session.toml").read_text())
    assert saved["corrections"][0]["joint"] == "LELB" and saved["corrections"][0]["with"] == "LKNE"
    result = blocker.args[0]
    cam1 = result.cameras[0]
    assert np.nanmean(cam1.points[5:10, 1, 1]) > np.nanmean(cam1.points[5:10, 7, 1])  # "elbow" now below "knee"
    panel.listing.setCurrentRow(0)
    panel.remove.click()
    assert window.model.corrections == ()


def test_demo_rendered_in_the_background_opens_on_the_gui_thread(window, qtbot, tmp_path):
    folder = tmp_path / "demo"
    with qtbot.waitSignal(window.frame_shown, timeout=120000):
        thread = window.start_demo(folder, 6)
        assert window.progress.isVisible()
    assert window.model.session is not None and window.model.folder == folder
    assert not window.progress.isVisible()
    assert not (tmp_path / "demo.partial").exists()
    thread.stop()
