"""Auto-sync in the window: the button, the shortcut, an unsure answer, and the offer after New session."""

from __future__ import annotations

import re
import tomllib

import numpy as np
from PySide6.QtCore import Qt

from tests.gui.test_actions import new_dialog
from tests.gui.test_main_window import CTRL, LEFT_BUTTON

DEMO_OFFSETS = (0, 7, -3)  # what the demo session was rendered with


def forget_offsets(folder):
    text = (folder / "session.toml").read_text()
    (folder / "session.toml").write_text(re.sub(r"offset = -?\d+", "offset = 0", text))


def saved_offsets(folder):
    return tuple(c["offset"] for c in tomllib.loads((folder / "session.toml").read_text())["cameras"])


def click_button(qtbot, box, text):
    (button,) = [b for b in box.buttons() if b.text() == text]
    qtbot.mouseClick(button, LEFT_BUTTON)


def test_the_auto_sync_button_finds_and_keeps_the_offsets(window, session_copy, qtbot):
    forget_offsets(session_copy)
    with qtbot.waitSignal(window.frame_shown, timeout=15000):
        window.open_session(session_copy)
    assert window.model.offsets == (0, 0, 0)
    with qtbot.waitSignal(window.sync_done, timeout=60000) as done:
        qtbot.mouseClick(window.auto_sync_button, LEFT_BUTTON)
        assert window.cancel_action.isEnabled() and not window.auto_sync_button.isEnabled()
    assert done.args[0] == DEMO_OFFSETS
    assert window.model.offsets == DEMO_OFFSETS and not window.model.dirty
    assert saved_offsets(session_copy) == DEMO_OFFSETS
    assert (session_copy / "session.toml.bak").exists()
    assert window.last_message.count("confidence") == 2 and "(low)" not in window.last_message
    assert "auto-synced" in window.status_label.text()
    assert [pane.offset.value() for pane in window.panes] == list(DEMO_OFFSETS)
    assert window.auto_sync_button.isEnabled() and not window.cancel_action.isEnabled()


def test_an_unsure_answer_asks_before_changing_anything(window, session_copy, qtbot):
    from chromocap.core.camera import ring_layout
    from chromocap.session.calibration import save_calibration

    forget_offsets(session_copy)
    save_calibration(session_copy / "calibration.toml",  # another rig's: no offset makes the views agree
                     ring_layout(560.0, height_mm=2200.0, aim_height_mm=500.0, first_angle_deg=50.0,
                                 distortion=np.array([-0.12, 0.02, 0.001, -0.001, 0.0])))
    with qtbot.waitSignal(window.frame_shown, timeout=15000):
        window.open_session(session_copy)
    before = (session_copy / "session.toml").read_text()
    with qtbot.waitSignal(window.sync_done, timeout=60000) as done:
        qtbot.keyClick(window, Qt.Key.Key_A, CTRL | Qt.KeyboardModifier.ShiftModifier)
    found = done.args[0]
    assert window.question.isVisible() and "Not sure of" in window.question.text()
    click_button(qtbot, window.question, "Keep the offsets")
    assert window.model.offsets == (0, 0, 0)
    assert (session_copy / "session.toml").read_text() == before
    with qtbot.waitSignal(window.sync_done, timeout=60000):
        window.auto_sync_action.trigger()
    click_button(qtbot, window.question, "Apply anyway")
    assert window.model.offsets == tuple(found) and saved_offsets(session_copy) == tuple(found)
    assert (session_copy / "session.toml.bak").read_text() == before


def test_cancel_stops_auto_sync_and_keeps_the_offsets(opened, qtbot):
    window = opened
    with qtbot.waitSignal(window.sync_done, timeout=60000) as done:
        window.auto_sync_action.trigger()
        window.cancel_action.trigger()
    assert done.args[0] is None and window.model.offsets == DEMO_OFFSETS
    assert "cancelled" in window.status_label.text() and window.auto_sync_action.isEnabled()


def test_a_new_session_from_separate_recordings_offers_auto_sync(window, demo_session, tmp_path, qtbot):
    dialog = new_dialog(window, qtbot)
    dialog.folder.setText(str(tmp_path / "new"))
    dialog.add_recordings([str(demo_session.folder / f"cam{i}.avi") for i in (1, 2, 3)])
    dialog.calibration_file.setChecked(True)
    dialog.calibration_path.setText(str(demo_session.folder / "calibration.toml"))
    with qtbot.waitSignal(window.frame_shown, timeout=15000):
        qtbot.mouseClick(dialog.buttons.button(dialog.buttons.StandardButton.Ok), LEFT_BUTTON)
    assert window.model.offsets == (0, 0, 0)
    offer = window.question
    assert offer.isVisible() and "Auto-sync" in offer.text()
    with qtbot.waitSignal(window.sync_done, timeout=60000) as done:
        click_button(qtbot, offer, "Auto-sync")
    assert done.args[0] == DEMO_OFFSETS and saved_offsets(tmp_path / "new") == DEMO_OFFSETS
