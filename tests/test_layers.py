"""Imports flow one way: the core and session layers never import Qt."""

from __future__ import annotations

import subprocess
import sys

import pytest


@pytest.mark.parametrize(
    "module",
    ["chromocap.core.colour", "chromocap.core.blobs", "chromocap.core.triangulation", "chromocap.core.synth",
     "chromocap.core.csm", "chromocap.session.processing", "chromocap.session.demo", "chromocap.cli"],
)
def test_no_qt_below_the_gui(module):
    code = f"import sys, {module}; bad = [m for m in sys.modules if m.startswith(('PySide6', 'pyqtgraph'))]; print(bad)"
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=True)
    assert result.stdout.strip() == "[]"


def test_core_does_not_import_the_session_layer():
    code = ("import sys, chromocap.core.synth, chromocap.core.labelling; "
            "print(sorted(m for m in sys.modules if m.startswith('chromocap.session')))")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=True)
    assert result.stdout.strip() == "[]"
