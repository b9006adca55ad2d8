"""Previewing one frame: what the review application shows while scrubbing."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from chromocap.session.preview import Previewer, PreviewRequest
from chromocap.session.processing import open_session, process_session


def test_preview_triangulates_a_single_frame(demo_session):
    previewer = Previewer(demo_session, demo_session.load_cameras())
    preview = previewer.analyse(PreviewRequest(7, 30, demo_session.offsets, demo_session.detection, segmentation=True))
    assert preview.request_id == 7 and preview.frame == 30
    assert [c.video_frame for c in preview.cameras] == [30, 37, 27]
    assert all(c.segmentation is not None and c.segmentation.shape == (480, 640) for c in preview.cameras)
    assert np.isfinite(preview.joints).all(axis=1).sum() >= 9
    previewer.close()


def test_after_processing_the_preview_shows_the_processed_labels(demo_session):
    result = process_session(open_session(demo_session), use_processes=False)
    previewer = Previewer(demo_session, demo_session.load_cameras())
    previewer.result = result
    for frame in (5, 40, 80):
        preview = previewer.analyse(PreviewRequest(frame, frame, demo_session.offsets, demo_session.detection))
        assert np.array_equal(preview.joints, result.track.joints[frame], equal_nan=True)
        for c, view in enumerate(preview.cameras):
            named = view.labels >= 0
            assert np.allclose(view.blobs.centres[view.labels[named]], result.cameras[c].points[frame][named])
            assert named.sum() == np.isfinite(result.cameras[c].points[frame, :, 0]).sum()
    previewer.close()


def test_the_preview_process_answers_as_the_previewer_does(demo_session):
    """Frames analysed in the child process (one ahead of each asked for) are the ones analysed here,
    stepping forward, jumping, and with a processed take; its errors come back as ChromocapErrors."""
    from chromocap.errors import ChromocapError
    from chromocap.session.preview_process import PreviewProcess

    cameras = demo_session.load_cameras()
    here = Previewer(demo_session, cameras)
    there = PreviewProcess()
    try:
        assert there.open(demo_session, cameras) == here.frame_counts
        for request_id, frame in enumerate((10, 11, 12, 40, 41, 3)):
            request = PreviewRequest(request_id, frame, demo_session.offsets, demo_session.detection)
            ours, theirs = here.analyse(request), there.analyse(request)
            assert theirs.request_id == request_id and theirs.frame == frame
            assert np.array_equal(ours.joints, theirs.joints, equal_nan=True)
            for a, b in zip(ours.cameras, theirs.cameras, strict=True):
                assert (a.image is None) == (b.image is None) and np.array_equal(a.labels, b.labels)
                if a.image is not None:
                    assert np.array_equal(a.image, b.image) and np.array_equal(a.bgra, b.bgra)
                    assert np.array_equal(a.blobs.centres, b.blobs.centres)
        result = process_session(open_session(demo_session), use_processes=False)
        here.result = result
        there.set_result(result)
        request = PreviewRequest(9, 13, demo_session.offsets, demo_session.detection)
        assert np.array_equal(there.analyse(request).joints, result.track.joints[13], equal_nan=True)
        assert np.array_equal(there.analyse(replace(request, request_id=10, frame=14)).cameras[0].blobs.centres,
                              here.analyse(replace(request, frame=14)).cameras[0].blobs.centres)
        (demo_session.video_path(1)).rename(demo_session.folder / "moved.avi")
        try:
            with pytest.raises(ChromocapError):
                there.open(demo_session, cameras)
        finally:
            (demo_session.folder / "moved.avi").rename(demo_session.video_path(1))
    finally:
        there.close()
        here.close()
