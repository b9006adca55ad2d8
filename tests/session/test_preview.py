"""Previewing one frame: what the review application shows while scrubbing."""

from __future__ import annotations

import numpy as np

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
