"""The frozen build (PyInstaller) is built and smoke-tested: demo, process, and the GUI opening and quitting."""

from __future__ import annotations

import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def test_frozen_build_runs():
    result = subprocess.run(["bash", str(ROOT / "installer" / "build.sh")], capture_output=True, text=True,
                            timeout=1200, cwd=ROOT)
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    assert "frozen build OK" in result.stdout
