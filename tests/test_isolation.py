"""The suite keeps out of the user's home: settings, recent sessions and the demo go elsewhere."""

from __future__ import annotations

import os
from pathlib import Path


def test_settings_and_data_live_in_the_suites_own_home(qapp):
    from PySide6.QtCore import QSettings

    from chromocap.gui.app import demo_folder

    own = Path(os.environ["HOME"]).parent
    assert own.name.startswith("chromocap-test-home-")
    assert Path.home().parent == own
    assert Path(QSettings("Chromocap", "Chromocap").fileName()).is_relative_to(own)
    assert demo_folder().is_relative_to(own)
