"""Imports flow one way: core -> session -> workers -> gui. Only workers and gui import Qt.

Every module of the installed package is checked (found with pkgutil), so a
new module cannot slip past.
"""

from __future__ import annotations

import pkgutil
import subprocess
import sys

import pytest

import chromocap

MODULES = sorted(m.name for m in pkgutil.walk_packages(chromocap.__path__, "chromocap."))
QT_FREE = [m for m in MODULES if not m.startswith(("chromocap.gui", "chromocap.workers"))]
CORE = [m for m in MODULES if m.startswith("chromocap.core")]


def imported_after(module: str) -> set[str]:
    code = f"import sys, {module}; print('\\n'.join(sorted(sys.modules)))"
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=True)
    return set(result.stdout.split())


def test_the_walk_finds_every_layer():
    for layer in ("chromocap.core.camera", "chromocap.session.processing", "chromocap.workers.process_worker",
                  "chromocap.gui.main_window", "chromocap.cli"):
        assert layer in MODULES


@pytest.mark.parametrize("module", QT_FREE)
def test_no_qt_below_the_workers(module):
    loaded = imported_after(module)
    assert not [m for m in loaded if m.startswith(("PySide6", "pyqtgraph"))]


@pytest.mark.parametrize("module", CORE)
def test_core_imports_nothing_above_it(module):
    loaded = imported_after(module)
    assert not [m for m in loaded if m.startswith(("chromocap.session", "chromocap.workers", "chromocap.gui"))]


@pytest.mark.parametrize("module", [m for m in MODULES if m.startswith("chromocap.session")])
def test_the_session_layer_imports_no_worker_or_window(module):
    loaded = imported_after(module)
    assert not [m for m in loaded if m.startswith(("chromocap.workers", "chromocap.gui"))]
