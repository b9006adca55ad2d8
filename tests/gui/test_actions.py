"""Every menu item, toolbar button and shortcut, used as a person uses them; dialogs answered.

File dialogs and questions are answered by patching the static QFileDialog /
QMessageBox calls the window makes, never by calling a slot with arguments a
signal would not send.
"""

from __future__ import annotations

import shutil
import threading
import tomllib

import numpy as np
import pytest
from PySide6.QtCore import Qt
from PySide6.QtWidgets import QApplication, QFileDialog, QMessageBox

from chromocap.core.csm import derive_markers, read_csm
from tests.gui.test_main_window import CTRL, LEFT_BUTTON, process

Buttons = QMessageBox.StandardButton


def answer_save_dialog(monkeypatch, path, filter_index=0, calls=None):
    from chromocap.gui.main_window import EXPORT_FORMATS

    chosen = list(EXPORT_FORMATS)[filter_index]

    def fake(*args, **kwargs):
        if calls is not None:
            calls.append(args)
        return str(path), chosen

    monkeypatch.setattr(QFileDialog, "getSaveFileName", fake)


def answer_question(monkeypatch, answer, asked=None):
    def fake(*args, **kwargs):
        if asked is not None:
            asked.append(args[2] if len(args) > 2 else "")
        return answer

    monkeypatch.setattr(QMessageBox, "question", fake)


def test_every_menu_item_is_in_a_menu_and_has_its_shortcut(window):
    texts = [a.text() for a in window.file_menu.actions() if a.text()]
    assert texts == ["New…", "Open…", "Capture…", "Save", "Open recent", "Export…", "Quit"]
    assert [a.text() for a in window.process_menu.actions()] == ["Process", "Auto-sync", "Cancel"]
    assert [a.text() for a in window.view_menu.actions()] == ["3D skeleton window"]
    shortcuts = {a.text(): a.shortcut().toString() for a in (
        window.new_action, window.open_action, window.save_action, window.process_action, window.export_action,
        window.quit_action, window.auto_sync_action, window.capture_action, window.view_3d_action)}
    assert shortcuts == {"New…": "Ctrl+N", "Open…": "Ctrl+O", "Save": "Ctrl+S", "Process": "Ctrl+P",
                         "Export…": "Ctrl+E", "Quit": "Ctrl+Q", "Auto-sync": "Ctrl+Shift+A",
                         "Capture…": "Ctrl+R", "3D skeleton window": "Ctrl+3"}
    toolbar = [window.toolbar.widgetForAction(a) for a in window.toolbar.actions()]
    assert all(b is not None for b in toolbar) and len(toolbar) == 5


def test_export_before_processing_says_what_to_do(opened, qtbot, monkeypatch, tmp_path):
    window = opened
    calls = []
    answer_save_dialog(monkeypatch, tmp_path / "x.csm", calls=calls)
    window.export_action.trigger()
    assert "Process the session first" in window.last_message and not calls


@pytest.mark.parametrize(("how", "filter_index", "derivation"), [
    ("shortcut", 0, "body"), ("menu", 1, "paper"), ("toolbar", 0, "body")])
def test_export_writes_the_take_in_the_chosen_derivation(opened, qtbot, tmp_path, monkeypatch, how, filter_index,
                                                         derivation):
    window = opened
    result = process(qtbot, window)
    target = tmp_path / "take"  # typed without an extension: the format's is added
    answer_save_dialog(monkeypatch, target, filter_index)
    if how == "shortcut":
        qtbot.keyClick(window, Qt.Key.Key_E, CTRL)
    elif how == "menu":
        window.export_action.trigger()
    else:
        qtbot.mouseClick(window.toolbar.widgetForAction(window.export_action), LEFT_BUTTON)
    written = tmp_path / "take.csm"
    assert written.exists(), window.last_message
    motion = read_csm(written)
    assert len(motion.markers) == 30 and len(motion.frames) == window.model.frame_count
    expected = derive_markers(result.track.joints, derivation)
    assert np.allclose(motion.points, expected, atol=1e-3, equal_nan=True)
    axes = "actor's own axes" if derivation == "body" else "world axes"
    assert str(written) in window.last_message and axes in window.last_message
    assert not [d for d in window.dialogs if d.icon() == QMessageBox.Icon.Critical]


def test_the_export_dialog_offers_every_format_and_each_reads_back(opened, qtbot, tmp_path, monkeypatch):
    from chromocap.gui.main_window import EXPORT_FORMATS
    from chromocap.session.exchange import read_motion
    from tests.session.test_exchange import bvh_forward_kinematics

    window = opened
    result = process(qtbot, window)
    suffixes = {suffix for suffix, _ in EXPORT_FORMATS.values()}
    assert suffixes == {".csm", ".c3d", ".trc", ".bvh", ".csv"}
    for index, (chosen, (suffix, options)) in enumerate(EXPORT_FORMATS.items()):
        target = tmp_path / f"take{index}"
        answer_save_dialog(monkeypatch, target, index)
        qtbot.keyClick(window, Qt.Key.Key_E, CTRL)
        written = target.with_suffix(suffix)
        assert written.exists(), (chosen, window.last_message)
        assert not [d for d in window.dialogs if d.icon() == QMessageBox.Icon.Critical], window.last_message
        for box in list(window.dialogs):  # the "Wrote ..." message, closed as a person would
            qtbot.keyClick(box, Qt.Key.Key_Return)
        if suffix == ".bvh":
            positions, parsed = bvh_forward_kinematics(written)
            assert parsed.nframes == window.model.frame_count and "LeftForeArm" in positions
            continue
        motion = read_motion(written)
        assert len(motion.frames) == window.model.frame_count, chosen
        if suffix in (".c3d", ".trc") and options.markers == "joints" and not options.y_up:
            assert np.allclose(motion.points, result.track.joints, atol=1e-3, equal_nan=True), chosen


def test_export_into_a_missing_folder_is_a_dialog(opened, qtbot, tmp_path, monkeypatch):
    window = opened
    process(qtbot, window)
    answer_save_dialog(monkeypatch, tmp_path / "nowhere" / "take.csm")
    qtbot.keyClick(window, Qt.Key.Key_E, CTRL)
    assert "nowhere" in window.last_message and "does not exist" in window.last_message
    assert not (tmp_path / "nowhere").exists()


def test_open_by_shortcut_menu_toolbar_and_recent(window, qtbot, session_copy, monkeypatch, settings):
    monkeypatch.setattr(QFileDialog, "getExistingDirectory", lambda *a, **k: str(session_copy))
    with qtbot.waitSignal(window.frame_shown, timeout=15000):
        qtbot.keyClick(window, Qt.Key.Key_O, CTRL)
    assert window.model.folder == session_copy
    with qtbot.waitSignal(window.frame_shown, timeout=15000):
        qtbot.mouseClick(window.toolbar.widgetForAction(window.open_action), LEFT_BUTTON)
    with qtbot.waitSignal(window.frame_shown, timeout=15000):
        window.open_action.trigger()
    assert settings.value("recent_sessions") in (str(session_copy), [str(session_copy)])
    (recent,) = window.recent.actions()
    assert recent.text() == str(session_copy)
    with qtbot.waitSignal(window.frame_shown, timeout=15000):
        recent.trigger()
    assert window.model.folder == session_copy


def test_missing_video_is_a_dialog_not_a_crash(window, session_copy, qtbot, monkeypatch):
    (session_copy / "cam2.avi").unlink()
    monkeypatch.setattr(QFileDialog, "getExistingDirectory", lambda *a, **k: str(session_copy))
    window.open_action.trigger()
    assert "cam2.avi" in window.last_message and "not found" in window.last_message
    assert window.dialogs and window.dialogs[-1].isVisible()
    assert not window.process_action.isEnabled()


def test_save_by_toolbar_and_menu(opened, qtbot, session_copy):
    window = opened
    window.panes[0].offset.setValue(2)
    qtbot.mouseClick(window.toolbar.widgetForAction(window.save_action), LEFT_BUTTON)
    assert [c["offset"] for c in tomllib.loads((session_copy / "session.toml").read_text())["cameras"]][0] == 2
    window.panes[0].offset.setValue(1)
    window.save_action.trigger()
    assert [c["offset"] for c in tomllib.loads((session_copy / "session.toml").read_text())["cameras"]][0] == 1


def test_process_and_cancel_from_the_menu(opened, qtbot):
    window = opened
    with qtbot.waitSignal(window.processing_done, timeout=60000) as blocker:
        window.process_action.trigger()
        window.cancel_action.trigger()
    assert blocker.args[0] is None and "cancelled" in window.status_label.text()


@pytest.mark.parametrize(("answer", "stays_open", "saved"), [
    (Buttons.Cancel, True, False), (Buttons.Save, False, True), (Buttons.Discard, False, False)])
def test_quit_with_unsaved_edits_asks_first(opened, qtbot, monkeypatch, session_copy, answer, stays_open, saved):
    window = opened
    window.panes[2].offset.setValue(4)
    asked = []
    answer_question(monkeypatch, answer, asked)
    qtbot.keyClick(window, Qt.Key.Key_Q, CTRL)
    assert len(asked) == 1 and "Save them" in asked[0]
    assert window.isVisible() == stays_open
    offsets = [c["offset"] for c in tomllib.loads((session_copy / "session.toml").read_text())["cameras"]]
    assert offsets == ([0, 7, 4] if saved else [0, 7, -3])


def test_quit_without_edits_does_not_ask(opened, qtbot, monkeypatch):
    window = opened
    asked = []
    answer_question(monkeypatch, Buttons.Cancel, asked)
    window.quit_action.trigger()
    assert not asked and not window.isVisible()


def new_dialog(window, qtbot):
    from chromocap.gui.new_session import NewSessionDialog

    qtbot.keyClick(window, Qt.Key.Key_N, CTRL)
    (dialog,) = [d for d in window.findChildren(NewSessionDialog) if d.isVisible()]
    return dialog


def test_new_session_by_shortcut_with_a_measured_rig(window, demo_session, tmp_path, qtbot, monkeypatch):
    dialog = new_dialog(window, qtbot)
    dialog.folder.setText(str(tmp_path / "new"))
    videos = [str(demo_session.folder / f"cam{i}.avi") for i in (1, 2, 3)]
    monkeypatch.setattr(QFileDialog, "getOpenFileNames", lambda *a, **k: (videos, ""))
    dialog.fps.setValue(12)
    qtbot.mouseClick(dialog.add_files, LEFT_BUTTON)
    assert dialog.videos.count() == 3 and dialog.fps.value() == 30  # read from the first video
    form = dialog.rig_form
    form.preset.setCurrentIndex(form.preset.findData("wide"))
    assert form.focal_px.value() == 560 and form.aim.value() == 950
    form.radius.setValue(3200)
    with qtbot.waitSignal(window.frame_shown, timeout=15000):
        qtbot.mouseClick(dialog.buttons.button(dialog.buttons.StandardButton.Ok), LEFT_BUTTON)
    from chromocap.session.calibration import load_calibration

    cams = load_calibration(tmp_path / "new" / "calibration.toml")
    assert len(cams) == 3 and np.allclose(np.hypot(*cams[0].position[:2]), 3200)
    assert cams[0].matrix[0, 0] == pytest.approx(560) and not cams[0].distortion.any()
    assert window.model.folder == tmp_path / "new"
    assert window.model.session.cameras[0].video.endswith("cam1.avi")


def test_focal_length_from_lens_and_sensor(window, qtbot):
    dialog = new_dialog(window, qtbot)
    form = dialog.rig_form
    form.width_px.setValue(1280)
    form.lens_mm.setValue(3.6)
    form.sensor_mm.setValue(4.8)
    (button,) = [b for b in form.findChildren(type(dialog.add_files)) if b.text() == "from lens and sensor"]
    qtbot.mouseClick(button, LEFT_BUTTON)
    assert form.focal_px.value() == pytest.approx(960)
    dialog.reject()


def test_new_session_from_a_calibration_file(window, demo_session, tmp_path, qtbot, monkeypatch):
    dialog = new_dialog(window, qtbot)
    dialog.folder.setText(str(tmp_path / "new"))
    dialog.add_recordings([str(demo_session.folder / f"cam{i}.avi") for i in (1, 2, 3)])
    monkeypatch.setattr(QFileDialog, "getOpenFileName",
                        lambda *a, **k: (str(demo_session.folder / "calibration.toml"), ""))
    qtbot.mouseClick(dialog.pick_calibration, LEFT_BUTTON)
    assert dialog.calibration_file.isChecked()
    with qtbot.waitSignal(dialog.created, timeout=5000):
        qtbot.mouseClick(dialog.buttons.button(dialog.buttons.StandardButton.Ok), LEFT_BUTTON)
    assert (tmp_path / "new" / "calibration.toml").read_text() == (demo_session.folder / "calibration.toml").read_text()


def test_new_session_over_an_existing_one_asks_and_keeps_backups(window, session_copy, qtbot, monkeypatch):
    before = (session_copy / "session.toml").read_text()
    calibration_before = (session_copy / "calibration.toml").read_text()
    dialog = new_dialog(window, qtbot)
    dialog.folder.setText(str(session_copy))
    dialog.add_recordings([str(session_copy / f"cam{i}.avi") for i in (1, 2, 3)])
    ok = dialog.buttons.button(dialog.buttons.StandardButton.Ok)
    asked = []
    answer_question(monkeypatch, Buttons.Cancel, asked)
    qtbot.mouseClick(ok, LEFT_BUTTON)
    assert asked and "already holds a session" in asked[0]
    assert (session_copy / "session.toml").read_text() == before and dialog.isVisible()
    answer_question(monkeypatch, Buttons.Yes)
    with qtbot.waitSignal(dialog.created, timeout=5000):
        qtbot.mouseClick(ok, LEFT_BUTTON)
    assert (session_copy / "session.toml.bak").read_text() == before
    assert (session_copy / "calibration.toml.bak").read_text() == calibration_before


def test_a_worker_failure_is_reported_and_the_window_recovers(opened, qtbot, monkeypatch):
    import chromocap.workers.process_worker as worker_module

    def broken(*args, **kwargs):
        raise RuntimeError("the process pool broke")

    window = opened
    monkeypatch.setattr(worker_module, "process_session", broken)
    assert process(qtbot, window) is None
    assert "RuntimeError: the process pool broke" in window.last_message
    assert window.dialogs[-1].isVisible()
    assert window.process_action.isEnabled() and not window.cancel_action.isEnabled()
    assert "failed" in window.status_label.text()


def test_an_exception_on_another_thread_is_shown_on_the_gui_thread(window, qtbot):
    from chromocap.gui.app import install_excepthook

    restore = install_excepthook(window)
    try:
        thread = threading.Thread(target=lambda: 1 / 0)
        thread.start()
        thread.join()
        qtbot.waitUntil(lambda: bool(window.dialogs), timeout=5000)
    finally:
        restore()
    assert "ZeroDivisionError" in window.last_message
    assert window.dialogs[-1].thread() is QApplication.instance().thread()


def test_a_truncated_video_is_shown_when_the_session_opens(window, session_copy, qtbot):
    data = (session_copy / "cam2.avi").read_bytes()
    (session_copy / "cam2.avi").write_bytes(data[: len(data) // 3])
    with qtbot.waitSignal(window.frame_shown, timeout=15000):
        assert window.open_session(session_copy)
    assert "cam2.avi" in window.last_message and "header says 97 frames" in window.last_message
    assert window.dialogs[-1].icon() == QMessageBox.Icon.Warning


def test_zeroed_offsets_are_called_a_sync_problem_after_processing(window, session_copy, qtbot):
    text = (session_copy / "session.toml").read_text()
    (session_copy / "session.toml").write_text(text.replace("offset = 7", "offset = 0").replace("offset = -3",
                                                                                                "offset = 0"))
    with qtbot.waitSignal(window.frame_shown, timeout=15000):
        assert window.open_session(session_copy)
    process(qtbot, window)
    assert "warning: sync:" in window.last_message and "cam2 by +7 frames" in window.last_message


def test_a_misspelt_key_is_one_clear_dialog(window, session_copy, qtbot):
    broken = session_copy.parent / "broken"
    shutil.copytree(session_copy, broken)
    text = (broken / "session.toml").read_text()
    (broken / "session.toml").write_text(text.replace("min_area", "min_aera"))
    assert not window.open_session(broken)
    assert "unknown key 'min_aera'" in window.last_message and "did you mean 'min_area'" in window.last_message


def test_new_dialog_buttons(window, demo_session, tmp_path, qtbot, monkeypatch):
    import cv2

    dialog = new_dialog(window, qtbot)
    monkeypatch.setattr(QFileDialog, "getExistingDirectory", lambda *a, **k: str(tmp_path / "chosen"))
    qtbot.mouseClick(dialog.browse_folder, LEFT_BUTTON)
    assert dialog.folder.text() == str(tmp_path / "chosen")
    frames = tmp_path / "frames"
    frames.mkdir()
    cv2.imwrite(str(frames / "0001.png"), np.zeros((48, 64, 3), np.uint8))
    monkeypatch.setattr(QFileDialog, "getExistingDirectory", lambda *a, **k: str(frames))
    qtbot.mouseClick(dialog.add_folder, LEFT_BUTTON)
    assert dialog.videos.item(0).text() == str(frames)
    dialog.videos.item(0).setSelected(True)
    qtbot.mouseClick(dialog.remove, LEFT_BUTTON)
    assert dialog.videos.count() == 0
    monkeypatch.setattr(QFileDialog, "getOpenFileName", lambda *a, **k: (str(demo_session.path), ""))
    qtbot.mouseClick(dialog.pick_markers, LEFT_BUTTON)
    assert dialog.markers_path.text() == str(demo_session.path)
    qtbot.mouseClick(dialog.buttons.button(dialog.buttons.StandardButton.Ok), LEFT_BUTTON)
    assert "at least two recordings" in dialog.problem.text() and dialog.isVisible()
    qtbot.mouseClick(dialog.buttons.button(dialog.buttons.StandardButton.Cancel), LEFT_BUTTON)
    assert not dialog.isVisible() and not (tmp_path / "chosen").exists()


def test_correction_frames_from_the_current_frame(opened, qtbot):
    window = opened
    panel = window.trajectory
    window.model.set_frame(12)
    qtbot.mouseClick(panel.from_here, LEFT_BUTTON)
    window.model.set_frame(20)
    qtbot.mouseClick(panel.to_here, LEFT_BUTTON)
    assert (panel.first.value(), panel.last.value()) == (12, 20)


def test_too_many_joints_on_one_colour_is_one_clear_dialog(window, session_copy, qtbot):
    text = (session_copy / "session.toml").read_text()
    (session_copy / "session.toml").write_text(text.replace('LELB = "yellow"', 'LELB = "red"'))
    assert not window.open_session(session_copy)
    assert "puts 3 joints on red (LSHO LELB LHIP)" in window.last_message
    assert window.model.session is None


def test_another_rigs_calibration_is_called_a_calibration_problem_after_processing(window, session_copy, qtbot):
    from chromocap.core.camera import ring_layout
    from chromocap.session.calibration import save_calibration

    save_calibration(session_copy / "calibration.toml",
                     ring_layout(560.0, height_mm=1800.0, aim_height_mm=900.0, first_angle_deg=20.0,
                                 distortion=np.array([-0.12, 0.02, 0.001, -0.001, 0.0])))
    with qtbot.waitSignal(window.frame_shown, timeout=15000):
        assert window.open_session(session_copy)
    process(qtbot, window)
    assert "warning: calibration:" in window.last_message
    assert window.dialogs[-1].icon() == QMessageBox.Icon.Warning
