"""Shared test set-up: headless Qt, data paths, and synthetic sessions made once per run."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

os.environ.setdefault("QT_QPA_PLATFORM", "offscreen")

from chromocap.session.demo import DemoSpec, write_demo_session  # noqa: E402

TESTS = Path(__file__).parent
SHARED_CSM = TESTS.parent.parent / "shared" / "data" / "csm"


def shared_csm(name: str) -> Path:
    """A file of the shared CSM samples, or skip the test where they are not beside the repo."""
    path = SHARED_CSM / name
    if not path.exists():
        pytest.skip(f"shared CSM sample {name} not found at {SHARED_CSM}")
    return path


@pytest.fixture(scope="session")
def demo_session(tmp_path_factory: pytest.TempPathFactory):
    """The default demo: 90 frames of the bundled jog, three cameras, unsynchronised starts."""
    folder = tmp_path_factory.mktemp("demo")
    return write_demo_session(folder, DemoSpec(frames=90))


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(1234)
