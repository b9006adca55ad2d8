"""The 3D skeleton in a window of its own: opened from the View menu, drawn at most 8 times a second."""

from __future__ import annotations

import numpy as np
from PySide6.QtCore import Qt
from PySide6.QtWidgets import QApplication, QWidget

import chromocap.gui.skeleton_view as skeleton_view


class _Item:
    """Stands in for a pyqtgraph.opengl item: records what it was given."""

    def __init__(self) -> None:
        self.calls: list[dict] = []

    def setData(self, **data) -> None:  # noqa: N802 (pyqtgraph's name)
        self.calls.append(data)


def _fake_gl_view() -> QWidget:
    view = QWidget()
    view.bones, view.joints, view.cameras = _Item(), _Item(), _Item()
    return view


def test_without_opengl_the_menu_item_says_so_and_stays_unticked(opened, qtbot):
    opened.view_3d_action.trigger()  # offscreen: no OpenGL
    assert not opened.view_3d_action.isChecked()
    assert "needs OpenGL" in opened.status_label.text()
    assert opened.skeleton.window_3d is None


def test_the_3d_window_opens_follows_the_frames_and_unticks_when_closed(opened, qtbot, monkeypatch):
    monkeypatch.setattr(skeleton_view, "_gl_view", _fake_gl_view)
    opened.view_3d_action.trigger()
    window = opened.skeleton.window_3d
    assert opened.view_3d_action.isChecked() and window is not None and window.isVisible()
    assert window.isWindow()  # its own window: no OpenGL widget inside the main window
    assert window.view.cameras.calls and len(window.view.cameras.calls[-1]["pos"]) == 3 * 16  # the rig's frusta
    drawn = len(window.view.bones.calls)
    assert drawn >= 1  # the current frame at once

    # Two frames in quick succession: the last one is always drawn, the 2D views' joints.
    with qtbot.waitSignal(opened.frame_shown, timeout=10000):
        opened.timeline.slider.setValue(10)
    with qtbot.waitSignal(opened.frame_shown, timeout=10000):
        opened.timeline.slider.setValue(11)
    qtbot.waitUntil(lambda: not window._timer.isActive(), timeout=2000)
    assert len(window.view.bones.calls) > drawn
    latest = opened.skeleton._joints
    assert np.array_equal(window.view.joints.calls[-1]["pos"], latest[np.all(np.isfinite(latest), axis=1)])

    window.close()  # by its title bar
    assert not opened.view_3d_action.isChecked()
    control_3 = (Qt.Key.Key_3, Qt.KeyboardModifier.ControlModifier)
    opened.activateWindow()  # as a person clicks the main window before the keys
    qtbot.waitUntil(lambda: QApplication.activeWindow() is opened, timeout=2000)
    qtbot.keyClick(opened, *control_3)  # open again by its shortcut
    assert window.isVisible() and opened.view_3d_action.isChecked()
    opened.activateWindow()
    qtbot.waitUntil(lambda: QApplication.activeWindow() is opened, timeout=2000)
    qtbot.keyClick(opened, *control_3)  # and close it the same way
    assert not window.isVisible() and not opened.view_3d_action.isChecked()

    opened.view_3d_action.trigger()
    assert window.isVisible()
    opened.model.dirty = False
    opened.close()  # the 3D window goes with the main one (else the application would not quit)
    assert not window.isVisible()


def test_frames_faster_than_the_interval_are_drawn_once_each_interval(qtbot):
    window = skeleton_view.Skeleton3DWindow(_fake_gl_view())
    qtbot.addWidget(window)
    poses = [np.full((12, 3), float(k)) for k in range(5)]
    for pose in poses:
        window.show_joints(pose)  # all within one interval
    assert len(window.view.joints.calls) == 1  # the first at once ...
    qtbot.waitUntil(lambda: len(window.view.joints.calls) == 2, timeout=1000)
    assert np.allclose(window.view.joints.calls[-1]["pos"], poses[-1])  # ... then the latest, not each one
    qtbot.wait(2 * skeleton_view.GL_INTERVAL_MS)
    assert len(window.view.joints.calls) == 2
