"""The Calibrate panel: its buttons run the steps on the worker thread, with progress, Cancel and errors."""

from __future__ import annotations

import pytest
from PySide6.QtCore import Qt

from chromocap.session.demo import CalibrationFootageSpec, demo_cameras, write_calibration_footage
from chromocap.session.session import load_session

LEFT_BUTTON = Qt.MouseButton.LeftButton


@pytest.fixture(scope="module")
def footage_session(demo_session, tmp_path_factory):
    """A copy of the demo session with short calibration footage of its rig."""
    import shutil

    folder = tmp_path_factory.mktemp("calibrate-gui") / "session"
    shutil.copytree(demo_session.folder, folder)
    write_calibration_footage(load_session(folder), demo_cameras(),
                              CalibrationFootageSpec(board_frames=20, wand_frames=150, floor_frames=5))
    return folder


def run_button(qtbot, window, text, timeout=120000):
    with qtbot.waitSignal(window.calibration_done, timeout=timeout) as blocker:
        qtbot.mouseClick(window.calibrate_panel.buttons[text], LEFT_BUTTON)
        assert window.calibrate_panel.cancel.isEnabled()
    return blocker.args[0]


def open_(qtbot, window, folder):
    with qtbot.waitSignal(window.frame_shown, timeout=15000):
        assert window.open_session(folder)


def test_wand_button_calibrates_the_poses(window, footage_session, qtbot, tmp_path):
    import shutil

    folder = tmp_path / "s"
    shutil.copytree(footage_session, folder)
    open_(qtbot, window, folder)
    lines = run_button(qtbot, window, "Poses and scale (wand)")
    assert lines is not None and sum("extrinsics cam" in line for line in lines) == 3
    assert "wand length" in window.calibrate_panel.report.toPlainText()
    assert (folder / "calibration.toml.bak").exists()
    assert window.model.session is not None and not window.calibrate_panel.cancel.isEnabled()


def test_refine_button_refines_from_the_take(opened, qtbot, session_copy):
    lines = run_button(qtbot, opened, "Refine from the take")
    assert lines is not None and sum(line.startswith("refine cam") for line in lines) == 3
    assert (session_copy / "calibration.toml.bak").exists()


def test_a_step_without_footage_is_a_dialog(opened, qtbot, session_copy):
    before = (session_copy / "calibration.toml").read_text()
    assert run_button(qtbot, opened, "Lenses (board)") is None
    assert "no board footage" in opened.last_message and opened.dialogs[-1].isVisible()
    assert (session_copy / "calibration.toml").read_text() == before
    assert opened.calibrate_panel.buttons["Lenses (board)"].isEnabled()


def test_cancel_leaves_the_calibration_alone(opened, qtbot, session_copy):
    before = (session_copy / "calibration.toml").read_text()
    panel = opened.calibrate_panel
    with qtbot.waitSignal(opened.calibration_done, timeout=60000) as blocker:
        qtbot.mouseClick(panel.buttons["Refine from the take"], LEFT_BUTTON)
        qtbot.mouseClick(panel.cancel, LEFT_BUTTON)
    assert blocker.args[0] is None and "cancelled" in opened.status_label.text()
    assert (session_copy / "calibration.toml").read_text() == before


def test_the_footage_view_shows_what_the_steps_find(window, footage_session, qtbot):
    open_(qtbot, window, footage_session)
    view = window.calibrate_panel.footage
    assert view.camera.currentText() == "cam1" and view.kind.currentText() == "board"
    found = []
    for frame in range(12):  # slide through the board footage as an operator would
        view.frame.setValue(frame)
        found.append(len(view.marks.getData()[0]))
    assert max(found) >= 8 and "board corners found" in view.found.text()
    view.kind.setCurrentText("wand")
    view.frame.setValue(40)
    x, y = view.marks.getData()
    assert len(x) == 2 and "every ball found" in view.found.text()
    assert view.image.rgb().shape == (480, 640, 3)
    view.kind.setCurrentText("floor")
    assert len(view.marks.getData()[0]) == 3
    view.camera.setCurrentText("cam3")
    assert len(view.marks.getData()[0]) == 3


def test_the_footage_view_without_footage_says_so(opened):
    view = opened.calibrate_panel.footage
    assert "no board footage for this camera" in view.found.text()
