"""Starting the review application: display check, Qt set-up, error dialogs, the demo."""

from __future__ import annotations

import logging
import os
import sys
import traceback
from pathlib import Path

from chromocap.gui.platform_check import display_problem

log = logging.getLogger(__name__)

AUTOQUIT_ENV = "CHROMOCAP_AUTOQUIT_MS"
"""When set, the application quits by itself after this many milliseconds (smoke tests)."""

DEMO_FRAMES = 120


def demo_folder() -> Path:
    """Where the bundled demo session is rendered on first use."""
    from PySide6.QtCore import QStandardPaths

    base = QStandardPaths.writableLocation(QStandardPaths.StandardLocation.AppDataLocation)
    return Path(base or Path.home() / ".chromocap") / "demo"


def run_gui(session: str | None = None) -> int:
    """Open the main window on `session`, or on the demo session when None. Returns the exit code."""
    problem = display_problem()
    if problem is not None:
        print(f"chromocap: error: {problem}", file=sys.stderr)
        return 2
    from PySide6.QtCore import QTimer
    from PySide6.QtWidgets import QApplication

    from chromocap.gui.main_window import MainWindow

    app = QApplication.instance() or QApplication(sys.argv[:1])
    app.setApplicationName("Chromocap")
    app.setOrganizationName("Chromocap")
    window = MainWindow()
    previous_hook = sys.excepthook

    def excepthook(kind, value, tb) -> None:
        log.error("unexpected error", exc_info=(kind, value, tb))
        window.show_error("".join(traceback.format_exception_only(kind, value)).strip(), "Unexpected error")

    sys.excepthook = excepthook
    window.show()
    demo_thread = None
    if session is not None:
        window.open_session(session)
    else:
        folder = demo_folder()
        if (folder / "session.toml").exists():
            window.open_session(folder)
        else:
            demo_thread = window.start_demo(folder, DEMO_FRAMES)
    autoquit = os.environ.get(AUTOQUIT_ENV)
    if autoquit:
        QTimer.singleShot(int(autoquit), app.quit)
    code = app.exec()
    if demo_thread is not None:
        demo_thread.stop()
    sys.excepthook = previous_hook
    return code
