"""Starting on a fresh desktop: a clear line instead of Qt's cryptic plugin abort."""

from __future__ import annotations

import os
import subprocess
import sys

import chromocap.gui.platform_check as check


def test_no_display_is_explained():
    problem = check.display_problem({"PATH": "/usr/bin"})
    assert problem is not None and "DISPLAY" in problem and "chromocap process" in problem


def test_missing_xcb_libraries_are_named_with_the_install_command(monkeypatch):
    monkeypatch.setattr(check.ctypes.util, "find_library", lambda name: None if "xcb" in name else f"lib{name}.so")
    problem = check.display_problem({"DISPLAY": ":0"})
    assert "libxcb-cursor0" in problem and "libxcb-icccm4" in problem and "libxcb-keysyms1" in problem
    assert "sudo apt-get install" in problem and "libegl1" not in problem


def test_offscreen_needs_nothing():
    assert check.display_problem({"QT_QPA_PLATFORM": "offscreen"}) is None


def test_gui_command_without_a_display_fails_cleanly():
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY", "QT_QPA_PLATFORM")}
    result = subprocess.run([sys.executable, "-m", "chromocap", "gui"], capture_output=True, text=True,
                            env=env, timeout=60)
    assert result.returncode == 2
    assert result.stderr.count("\n") == 1 and "DISPLAY" in result.stderr and "Traceback" not in result.stderr


def test_gui_smoke_opens_a_session_and_quits(demo_session, tmp_path):
    env = dict(os.environ, QT_QPA_PLATFORM="offscreen", CHROMOCAP_AUTOQUIT_MS="2500",
               XDG_DATA_HOME=str(tmp_path), XDG_CONFIG_HOME=str(tmp_path), HOME=str(tmp_path))
    result = subprocess.run([sys.executable, "-m", "chromocap", "gui", str(demo_session.folder)],
                            capture_output=True, text=True, env=env, timeout=120)
    assert result.returncode == 0, result.stderr
    assert "Traceback" not in result.stderr


def test_first_start_renders_the_demo_in_the_background_and_quits_cleanly(tmp_path):
    env = dict(os.environ, QT_QPA_PLATFORM="offscreen", CHROMOCAP_AUTOQUIT_MS="3000",
               XDG_DATA_HOME=str(tmp_path), XDG_CONFIG_HOME=str(tmp_path), HOME=str(tmp_path))
    result = subprocess.run([sys.executable, "-m", "chromocap"], capture_output=True, text=True, env=env, timeout=120)
    assert result.returncode == 0, result.stderr
    assert "Traceback" not in result.stderr and "Destroyed while thread" not in result.stderr
    # Quitting mid-render leaves no half-written demo to open next time.
    assert not list(tmp_path.rglob("session.toml"))
