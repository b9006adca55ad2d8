"""Processing: progress, cancellation, and workers that agree with each other."""

from __future__ import annotations

import threading

import numpy as np
import pytest

from chromocap.core.blobs import Blobs, detect_blobs_in_frames
from chromocap.session.processing import Cancelled, _pack, _unpack, open_session, process_session


def test_threads_and_processes_give_the_same_result(demo_session):
    opened = open_session(demo_session)
    a = process_session(opened, use_processes=True)
    b = process_session(opened, use_processes=False)
    assert np.array_equal(a.track.joints, b.track.joints, equal_nan=True)
    assert a.views.shape == (opened.session_frames, 12, 3)


@pytest.mark.parametrize("use_processes", [True, False])
def test_progress_reaches_the_total(demo_session, use_processes):
    calls = []
    process_session(open_session(demo_session), progress=lambda d, t: calls.append((d, t)),
                    use_processes=use_processes)
    done, total = calls[-1]
    assert done == total == 90 + 90 + 87  # the third camera starts 3 frames late
    assert all(a[0] <= b[0] for a, b in zip(calls, calls[1:], strict=False))


@pytest.mark.parametrize("use_processes", [True, False])
def test_stop_cancels(demo_session, use_processes):
    stop = threading.Event()

    def progress(done, total):
        if done > 0:
            stop.set()

    with pytest.raises(Cancelled):
        process_session(open_session(demo_session), progress=progress, stop=stop, use_processes=use_processes)


def test_negative_offset_means_no_image_there(demo_session):
    result = process_session(open_session(demo_session), use_processes=False)
    late = result.cameras[2]
    assert not late.has_image[:3].any() and late.has_image[3:].all()
    assert np.all(np.isnan(late.points[:3]))


def test_balls_of_another_size_than_the_session_says_are_noticed(demo_session):
    """The demo's balls are 50 mm across; a session that says 100 mm is told, and its centres still fit."""
    from dataclasses import replace

    said = replace(demo_session, rig_calibration={"balls": {"diameter_mm": 100.0}})
    result = process_session(open_session(said), use_processes=False)
    notes = [w for w in result.warnings if "[calibration.balls]" in w]
    assert len(notes) == 1 and "diameter_mm is 100" in notes[0]
    measured = float(notes[0].split("look ")[1].split(" mm")[0])
    assert 42 <= measured <= 58
    right = process_session(open_session(demo_session), use_processes=False)
    assert not [w for w in right.warnings if "[calibration.balls]" in w]
    assert np.nanmedian(np.abs(result.track.joints - right.track.joints)) < 0.5  # fitted for the balls seen


def test_a_batch_of_blobs_crosses_to_the_main_process_whole(demo_session):
    from chromocap.session.video import VideoSource

    session = demo_session
    with VideoSource(session.video_path(0)) as video:
        frames = [frame for _, (_, frame) in zip(range(5), video.frames(), strict=False)]
    found = detect_blobs_in_frames(frames, session.detection)
    found[1] = Blobs.empty()
    found[2] = Blobs(*(getattr(found[2], name) for name in ("centres", "centroids", "areas", "colours", "bboxes",
                                                             "radii")))  # no moments kept
    back = _unpack(_pack(found))
    assert len(back) == len(found) and len(back[1]) == 0
    for sent, got in zip(found, back, strict=True):
        for name in ("centres", "centroids", "areas", "colours", "bboxes", "radii"):
            assert np.array_equal(getattr(sent, name), getattr(got, name))
            assert getattr(sent, name).dtype == getattr(got, name).dtype
        assert got.moments.shape == (len(sent), 10)
        if sent.moments is None:
            assert np.isnan(got.moments).all()
        else:
            assert np.array_equal(got.moments, sent.moments, equal_nan=True)
