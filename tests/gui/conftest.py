"""Qt fixtures: a real main window on a copy of the demo session, settings kept in tmp_path."""

from __future__ import annotations

import shutil

import pytest
from PySide6.QtCore import QSettings


@pytest.fixture
def session_copy(demo_session, tmp_path):
    folder = tmp_path / "session"
    shutil.copytree(demo_session.folder, folder)
    return folder


@pytest.fixture
def settings(tmp_path):
    return QSettings(str(tmp_path / "settings.ini"), QSettings.Format.IniFormat)


@pytest.fixture
def window(qtbot, settings):
    from chromocap.gui.main_window import MainWindow

    win = MainWindow(settings)

    def forget_edits(w):  # closing at teardown must not stop to ask about unsaved edits
        w.model.dirty = False

    qtbot.addWidget(win, before_close_func=forget_edits)
    win.resize(1400, 900)
    win.show()
    yield win
    win.model.dirty = False
    win.shutdown()


@pytest.fixture
def opened(window, session_copy, qtbot):
    """The window with the demo session open and its first frame drawn."""
    with qtbot.waitSignal(window.frame_shown, timeout=15000):
        assert window.open_session(session_copy)
    return window
