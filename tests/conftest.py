"""Shared test set-up: headless Qt, data paths, and synthetic sessions made once per run."""

from __future__ import annotations

import atexit
import os
import re
import shutil
import tempfile
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

os.environ.setdefault("QT_QPA_PLATFORM", "offscreen")

# The suite never touches the user's own settings, recent sessions, demo or home:
# every process it starts (Qt's QSettings and QStandardPaths, subprocesses, the
# frozen build's smoke test) sees a home of its own, made fresh for this run.
_HOME = Path(tempfile.mkdtemp(prefix="chromocap-test-home-"))
atexit.register(shutil.rmtree, _HOME, ignore_errors=True)  # each test process (xdist: each worker) its own
for _name, _sub in (("HOME", "home"), ("XDG_CONFIG_HOME", "config"), ("XDG_DATA_HOME", "data"),
                    ("XDG_CACHE_HOME", "cache")):
    os.environ[_name] = str(_HOME / _sub)
    (_HOME / _sub).mkdir()

from chromocap.session.demo import DemoSpec, write_demo_session  # noqa: E402

TESTS = Path(__file__).parent
CSM_SAMPLES = TESTS / "data" / "csm"
"""Real motion-capture takes in CSM (see its README.md for where they come from)."""


def csm_sample(name: str) -> Path:
    """A real CSM take kept with the tests."""
    path = CSM_SAMPLES / name
    if not path.is_file():
        raise FileNotFoundError(path)
    return path


@pytest.fixture(scope="session")
def demo_session(tmp_path_factory: pytest.TempPathFactory):
    """The default demo: 90 frames of the bundled jog, three cameras, unsynchronised starts."""
    folder = tmp_path_factory.mktemp("demo")
    return write_demo_session(folder, DemoSpec(frames=90))


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(1234)


_FIGURES = "figures"


@pytest.fixture
def report(request: pytest.FixtureRequest) -> Callable[[str], None]:
    """Call with what a test measured (one or more lines of figures): printed at the end of the run under
    "figures measured", in the tests' order, whichever process ran the test (the suite runs one process per
    core, whose own output is not shown)."""
    def add(text: str) -> None:
        request.node.user_properties.append((_FIGURES, text))

    return add


def _in_order(nodeid: str) -> list[str | int]:
    """A test id's sort key with its numbers as numbers (r=5px before r=12px)."""
    return [int(part) if part.isdigit() else part for part in re.split(r"(\d+)", nodeid)]


def pytest_terminal_summary(terminalreporter: pytest.TerminalReporter) -> None:
    measured = sorted(((report.nodeid, text) for outcome in ("passed", "failed")
                       for report in terminalreporter.stats.get(outcome, ()) if report.when == "call"
                       for key, text in report.user_properties if key == _FIGURES), key=lambda m: _in_order(m[0]))
    if measured:
        terminalreporter.section("figures measured")
        for _, text in measured:
            for line in text.splitlines():
                terminalreporter.write_line(f"  {line}")
