"""The output folder: written as one set, read back while it matches the session."""

from __future__ import annotations

import shutil
from dataclasses import replace

import numpy as np
import pytest

from chromocap.core.colour import DetectionSettings
from chromocap.core.corrections import LabelCorrection
from chromocap.session.processing import open_session, process_session
from chromocap.session.results import load_outputs, write_outputs


@pytest.fixture(scope="module")
def processed(demo_session, tmp_path_factory):
    folder = tmp_path_factory.mktemp("processed") / "session"
    shutil.copytree(demo_session.folder, folder)
    session = replace(demo_session, folder=folder)
    opened = open_session(session)
    result = process_session(opened)
    write_outputs(result, session, folder / "out")
    return session, opened, result


def test_a_take_reads_back_as_it_was_written(processed):
    session, opened, result = processed
    loaded = load_outputs(session, opened.frame_counts)
    assert loaded is not None
    assert np.allclose(loaded.track.joints, result.track.joints, atol=1e-3, equal_nan=True)
    assert np.allclose(loaded.errors, result.errors, atol=1e-3, equal_nan=True)
    assert np.array_equal(loaded.views, result.views)
    assert np.array_equal(loaded.status, result.status)
    assert np.array_equal(loaded.suspect, result.suspect)
    for ours, theirs in zip(loaded.cameras, result.cameras, strict=True):
        assert np.allclose(ours.points, theirs.points, atol=1e-3, equal_nan=True)
        assert np.array_equal(ours.flags, theirs.flags)
        assert np.array_equal(ours.has_image, theirs.has_image)
    assert loaded.summary() == result.summary()


@pytest.mark.parametrize("change", [
    lambda s: s.with_offsets((0, 6, -3)),
    lambda s: replace(s, detection=DetectionSettings(min_value=70)),
    lambda s: replace(s, corrections=(LabelCorrection("cam1", 0, 3, "LSHO", "clear"),)),
])
def test_a_take_processed_with_other_settings_is_not_shown(processed, change):
    session, opened, _ = processed
    assert load_outputs(change(session), opened.frame_counts) is None


def test_no_take_without_outputs(demo_session):
    assert load_outputs(demo_session, [90, 97, 87], demo_session.folder / "nothing-here") is None
