"""Starting the review application: display check, Qt set-up, error dialogs, the demo."""

from __future__ import annotations

import logging
import os
import sys
import threading
import traceback
from collections.abc import Callable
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


def install_excepthook(window) -> Callable[[], None]:
    """Log any uncaught exception and show it in `window` without quitting.

    The exception may be raised on any thread (a worker's, or a Python
    thread's); the dialog is built on the GUI thread through the window's
    `unexpected_error` signal, which Qt queues across threads. Returns a
    function that puts the previous hooks back.
    """
    previous_hook, previous_thread_hook = sys.excepthook, threading.excepthook

    def report(kind, value, tb) -> None:
        log.error("unexpected error", exc_info=(kind, value, tb))
        window.unexpected_error.emit("".join(traceback.format_exception_only(kind, value)).strip())

    sys.excepthook = report
    threading.excepthook = lambda args: report(args.exc_type, args.exc_value, args.exc_traceback)

    def restore() -> None:
        sys.excepthook, threading.excepthook = previous_hook, previous_thread_hook

    return restore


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
    restore_hooks = install_excepthook(window)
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
    restore_hooks()
    return code
