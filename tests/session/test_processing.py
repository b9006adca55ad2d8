"""Processing: progress, cancellation, and workers that agree with each other."""

from __future__ import annotations

import threading

import numpy as np
import pytest

from chromocap.core.blobs import Blobs, detect_blobs_in_frames
from chromocap.core.colour import DetectionSettings
from chromocap.session.detection import (
    CAMERA_LEAD,
    DETECTION_BATCH,
    FINAL_BATCH,
    _detect_camera,
    _Pacer,
    _pack,
    _unpack,
)
from chromocap.session.processing import Cancelled, open_session, process_session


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


def test_a_camera_hands_on_its_last_frames_in_small_batches(demo_session):
    """Whole batches until the camera's last DETECTION_BATCH frames, then batches of FINAL_BATCH at most, every
    frame once and in order, then the end."""
    messages = []
    _detect_camera(demo_session, 0, lambda *m: messages.append(m), threading.Event(), _Pacer([0]))
    batches = [frames for _, frames, _ in messages[:-1]]
    assert messages[-1][1] is None
    assert [f for frames in batches for f in frames] == list(range(90))  # the demo's 90 frames
    last_stretch = 90 - DETECTION_BATCH
    early = [len(frames) for frames in batches if frames[-1] < last_stretch]
    late = [len(frames) for frames in batches if frames[0] > last_stretch]
    assert early == [DETECTION_BATCH] * len(early) and early
    assert late and all(size <= FINAL_BATCH for size in late) and sum(late) >= DETECTION_BATCH - FINAL_BATCH


def test_a_batch_of_blobs_crosses_to_the_main_process_whole(demo_session):
    from chromocap.session.video import VideoSource

    session = demo_session
    with VideoSource(session.video_path(0)) as video:
        frames = [frame for _, (_, frame) in zip(range(5), video.frames(), strict=False)]
    found = detect_blobs_in_frames(frames, session.detection)
    found[1] = Blobs.empty()
    found[2] = Blobs(*(getattr(found[2], name) for name in ("centres", "centroids", "areas", "colours", "bboxes",
                                                             "radii")))  # no moments or outlines kept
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
        if sent.outlines is None:
            assert got.outlines.counts.tolist() == [0] * len(sent) and not len(got.outlines.points)
        else:
            for name in ("counts", "points", "weights"):
                assert np.array_equal(getattr(got.outlines, name), getattr(sent.outlines, name))
    assert sum(len(b.outlines.points) for b in back) > 0


def test_each_view_gets_the_outline_of_the_blob_it_is_the_centre_of(demo_session):
    from chromocap.session.processing import _views_outlines
    from chromocap.session.video import VideoSource

    with VideoSource(demo_session.video_path(0)) as video:
        frames = [frame for _, (_, frame) in zip(range(3), video.frames(), strict=False)]
    found = detect_blobs_in_frames(frames, demo_session.detection)
    blobs = [found[0], None, found[2]]
    centres = np.full((3, 12, 2), np.nan)
    centres[0, 4], centres[0, 7] = found[0].centres[1], found[0].centres[0]
    centres[2, 0] = found[2].centres[len(found[2]) - 1]
    centres[2, 1] = found[2].centres[0] + 0.25  # no blob's centre: a view placed otherwise
    points, weights, counts = _views_outlines(blobs, centres)

    def outline(b: Blobs, k: int) -> tuple[np.ndarray, np.ndarray]:
        start = int(b.outlines.counts[:k].sum())
        stop = start + int(b.outlines.counts[k])
        return b.outlines.points[start:stop], b.outlines.weights[start:stop] / 255

    expected = [outline(found[0], 1), outline(found[0], 0), outline(found[2], len(found[2]) - 1)]
    assert counts.reshape(3, 12)[[0, 0, 2, 2], [4, 7, 0, 1]].tolist() == [len(p) for p, _ in expected] + [0]
    assert counts.sum() == sum(len(p) for p, _ in expected)
    # Views in order: frame 0's joints 4 and 7, then frame 2's joint 0.
    assert np.array_equal(points, np.concatenate([p for p, _ in expected]))
    assert np.allclose(weights, np.concatenate([w for _, w in expected]))


def test_a_view_with_its_point_behind_the_camera_has_no_visible_share():
    from chromocap.core.camera import ring_layout
    from chromocap.session.processing import visible_share

    cameras = ring_layout(600.0)  # three cameras 3 m from the centre, looking in
    points = np.array([[0.0, 0.0, 1200.0], [0.0, 0.0, 1000.0], [4000.0, 0.0, 1200.0]])  # the last behind camera 1
    depth = np.stack([cam.to_camera(points)[:, 2] for cam in cameras])
    assert depth[0, 2] < 0 < depth[1:, 2].min()
    radii = 600.0 * 25.0 / np.abs(depth)  # what 50 mm balls measure at those depths
    areas = np.round(np.pi * radii**2).astype(int)
    areas[1, 0] //= 2  # half hidden in camera 2
    share = visible_share(cameras, points, areas, radii)
    assert np.isnan(share[0, 2])  # behind: no share, and it sways no other
    assert np.allclose(np.delete(share.ravel(), [2, 3]), 1.0, atol=0.02)  # every other fully seen view ...
    assert share[1, 0] == pytest.approx(0.5, abs=0.02)  # ... but the half-hidden one


def test_a_camera_far_ahead_waits_for_the_others_and_none_waits_for_a_finished_one():
    pacer = _Pacer([0, 0, 0])
    stop = threading.Event()
    ahead = threading.Thread(target=pacer.reached, args=(0, CAMERA_LEAD + 16, stop))
    ahead.start()
    ahead.join(0.2)
    assert ahead.is_alive()  # cameras 1 and 2 are still at frame 0
    pacer.reached(1, 8, stop)  # behind camera 0, so it goes on at once
    pacer.finished(2)
    ahead.join(0.2)
    assert ahead.is_alive()  # camera 1 is still too far behind
    pacer.reached(1, 32, stop)
    ahead.join(2.0)
    assert not ahead.is_alive()
    pacer.finished(1)
    pacer.reached(0, 10**6, stop)  # every other camera has finished: nothing to wait for


def test_stopping_releases_a_waiting_camera():
    pacer = _Pacer([0, 0])
    stop = threading.Event()
    ahead = threading.Thread(target=pacer.reached, args=(0, 10 * CAMERA_LEAD, stop))
    ahead.start()
    stop.set()
    ahead.join(2.0)
    assert not ahead.is_alive()


def test_a_view_of_another_ball_loses_its_name_but_a_partly_hidden_one_keeps_it():
    from chromocap.core.camera import Rig, ring_layout
    from chromocap.core.triangulation import triangulate
    from chromocap.session.processing import _views_of_other_balls

    cams = ring_layout(560, aim_height_mm=950)
    points = np.array([[0.0, 0.0, 1000.0], [100.0, 50.0, 1200.0]])
    pixels = Rig.of(cams).project(points)  # (3, 2, 2)
    pixels[1, 0] += [30.0, 0.0]  # camera 2 named another ball's blob for the first point
    pixels[2, 1] += [3.0, 0.0]  # camera 3 sees the second ball partly hidden: off by less than its radius
    radii = np.full((3, 2), 5.0)
    solved = triangulate(cams, pixels)
    other = _views_of_other_balls(cams, solved, pixels, radii)
    assert other.tolist() == [[False, False], [True, False], [False, False]]


def test_a_whole_ball_left_out_beyond_its_radius_is_another_ball():
    """A hidden wrist behind the hip of its colour: the camera's blob is the hip's whole ball, a little farther
    from the wrist's image than a ball's radius (under `OTHER_BALL_PX` and two radii), and left out."""
    from chromocap.core.camera import Rig, ring_layout
    from chromocap.core.triangulation import triangulate
    from chromocap.session.processing import OTHER_BALL_PX, _depths, _views_of_other_balls

    cams = ring_layout(560, aim_height_mm=950)
    points = np.array([[0.0, 0.0, 1000.0], [100.0, 50.0, 1200.0], [-80.0, 40.0, 900.0], [50.0, -60.0, 1100.0]])
    pixels = Rig.of(cams).project(points)  # (3, 4, 2)
    radius_mm = 50.0
    depth, focal = _depths(cams, points)
    assert (focal * radius_mm / depth).max() < 10.0 < 2 * (focal * radius_mm / depth).min()
    pixels[1, 0] += [0.0, 10.5]  # the other ball, whole: farther than its radius, nearer than its diameter
    pixels[1, 1] += [0.0, 10.5]  # as far off, but only a third of a ball shows: a partly hidden one
    pixels[1, 2] += [0.0, 10.5]  # as far off, and twice a ball's area: two balls merged
    pixels[2, 3] += [0.0, 7.0]  # a whole ball off by less than its radius (a bad centre)
    assert OTHER_BALL_PX > 10.5
    share = np.ones((3, 4))
    share[1, 1], share[1, 2] = 0.35, 2.0
    areas = np.pi * (focal * radius_mm / depth) ** 2 * share  # the blobs' pixel counts
    solved = triangulate(cams, pixels)
    assert not solved.views[:3, 1].any() and not solved.views[3, 2]  # all four left out
    radii = np.sqrt(areas / np.pi)  # the blobs' own
    whole = _views_of_other_balls(cams, solved, pixels, radii, (areas, share))
    assert whole.tolist() == [[False] * 4, [True, False, False, False], [False] * 4]
    assert not _views_of_other_balls(cams, solved, pixels, radii).any()  # without the shares: too near


def test_forked_workers_finish_and_the_parent_keeps_its_opencv_threads(demo_session):
    """OpenCV's threads spin in every camera worker unless each runs one; a forked worker cannot set it
    itself (it would wait forever on threads that did not come with it), even after the parent used them."""
    import cv2

    cv2.threshold(np.zeros((1000, 1000), np.uint8), 1, 255, cv2.THRESH_BINARY)  # the parent's threads run
    before = cv2.getNumThreads()
    finished = []
    runner = threading.Thread(target=lambda: finished.append(
        process_session(open_session(demo_session), start_method="fork")))
    runner.start()
    runner.join(timeout=120)
    assert finished, "forked camera workers did not finish"
    assert cv2.getNumThreads() == before


def test_camera_workers_see_one_opencv_thread(demo_session):
    """Each camera worker, forked or started afresh, detects on one OpenCV thread."""
    from chromocap.session.detection import CameraWorkers

    for method in ("fork", "spawn"):
        with CameraWorkers(demo_session, start_method=method) as workers:
            counts = [workers._executor.submit(_opencv_threads).result() for _ in range(3)]
            workers.gather(open_session(demo_session), None, threading.Event(), lambda detections: None)
        assert counts == [1, 1, 1], (method, counts)


def _opencv_threads() -> int:
    import cv2

    return cv2.getNumThreads()


def test_a_triangulation_shared_with_a_spare_worker_matches_one_made_alone(demo_session, rng):
    """Half of a long take's points solved in a spare camera worker: the same points, errors and views."""
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    from chromocap.core.camera import Rig
    from chromocap.core.triangulation import triangulate
    from chromocap.session.detection import SpareWorkers
    from chromocap.session.processing import SHARED_POINTS, _triangulate

    cameras = open_session(demo_session).cameras
    count = SHARED_POINTS + 501
    points = rng.uniform([-800, -800, 0], [800, 800, 1800], (count, 3))
    pixels = Rig.of(cameras).project(points) + rng.normal(0, 0.5, (len(cameras), count, 2))
    pixels[rng.integers(0, len(cameras), count // 3), rng.integers(0, count, count // 3)] = np.nan
    pixels[0, :40] += 25  # views an outlier test drops
    weights = rng.uniform(0.1, 1.0, (len(cameras), count))
    with ProcessPoolExecutor(1, mp_context=multiprocessing.get_context("fork")) as pool:
        shared = _triangulate(SpareWorkers(pool), cameras, pixels, weights)
    alone = triangulate(cameras, pixels, weights=weights)
    assert np.allclose(shared.points, alone.points, atol=1e-9, equal_nan=True)
    assert np.allclose(shared.errors, alone.errors, atol=1e-9, equal_nan=True)
    assert np.array_equal(shared.views, alone.views)
    assert (~shared.views[:40, 0]).sum() > 30


def test_a_call_beside_runs_here_when_no_worker_can_take_it(demo_session):
    from concurrent.futures import ThreadPoolExecutor

    from chromocap.session.detection import SpareWorkers

    assert SpareWorkers(None).beside(max, 2, 5)() == 5
    pool = ThreadPoolExecutor(1)
    pool.shutdown()
    assert SpareWorkers(pool).beside(max, 2, 7)() == 7


def test_a_long_take_lets_its_camera_workers_go_before_the_finishing(demo_session, monkeypatch):
    """Up to SPARE_WORKERS_UP_TO frames the idle workers take calls beside this process; past it they
    have ended once the videos are decoded, and the calls run here."""
    import os
    import threading

    from chromocap.session import detection

    opened = open_session(demo_session)
    for limit, elsewhere in ((opened.session_frames, True), (opened.session_frames - 1, False)):
        monkeypatch.setattr(detection, "SPARE_WORKERS_UP_TO", limit)
        with detection.CameraWorkers(demo_session, start_method="fork") as workers:
            workers.gather(opened, None, threading.Event(), lambda detections: None)
            assert (workers.spare.beside(os.getpid)() != os.getpid()) == elsewhere
            assert bool(workers._executor._processes) == elsewhere


LEAVE_AT_ONCE = r"""
import os, sys, threading
from pathlib import Path
from chromocap.session.detection import CameraWorkers, open_session
from chromocap.session.session import load_session
session = load_session(Path(sys.argv[1]))
with CameraWorkers(session) as workers:
    workers.gather(open_session(session), None, threading.Event(), lambda detections: None)
    print(" ".join(str(pid) for pid in workers._executor._processes), flush=True)
os._exit(0)  # as the command line leaves once its files are written
"""


def test_camera_workers_end_with_the_process_that_started_them(demo_session):
    """Finished workers are not waited for; when the command leaves at once they must not linger."""
    import subprocess
    import sys
    import time
    from pathlib import Path

    printed = subprocess.run([sys.executable, "-c", LEAVE_AT_ONCE, str(demo_session.folder)], capture_output=True,
                             text=True, timeout=120, check=True).stdout
    pids = [int(pid) for pid in printed.split()]
    assert len(pids) == 3

    def alive(pid: int) -> bool:
        try:
            state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
        except OSError:
            return False
        return state != "Z"

    deadline = time.monotonic() + 10
    while any(alive(pid) for pid in pids) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not any(alive(pid) for pid in pids), [pid for pid in pids if alive(pid)]


def test_a_ball_hidden_behind_its_twin_leaves_the_one_blob_to_the_ball_in_front():
    """Where both joints of a colour lie on one blob no bigger than one ball, the ball nearer the camera hides
    the other: the blob is the front ball's (a seated actor's elbow, the hip behind it, was named in neither)."""
    from chromocap.core.blobs import OUTLINE_MOMENTS
    from chromocap.core.tracking import MERGED
    from chromocap.session.processing import _ViewSplitter

    elbow, hip = 4, 6
    count_c, frame_count = 2, 1
    pixels = np.full((count_c, frame_count, 12, 2), np.nan)
    per_view = (pixels, np.zeros((count_c, frame_count, 12)), np.zeros((count_c, frame_count, 12)),
                np.full((count_c, frame_count, 12, 2), np.nan),
                np.full((count_c, frame_count, 12, len(OUTLINE_MOMENTS)), np.nan))
    flags = np.zeros((count_c, frame_count, 12), np.uint8)
    flags[0, 0, [elbow, hip]] = MERGED
    images = np.full((count_c, frame_count, 12, 2), np.nan)
    images[0, 0, elbow], images[0, 0, hip] = [300.0, 200.0], [302.0, 201.0]
    depth = np.full((count_c, frame_count, 12), 3000.0)
    depth[0, 0, hip] = 3200.0  # behind the elbow
    guessed = np.zeros((frame_count, 12), bool)
    splitter = _ViewSplitter(None, per_view, flags, np.zeros((frame_count, 12, 3)), images,
                             np.full((count_c, frame_count, 12), 5.0), 25.0, np.zeros(flags.shape, bool), depth,
                             guessed, [DetectionSettings()] * count_c)
    one_ball = Blobs(np.array([[300.2, 200.1]]), np.array([[300.0, 200.0]]), np.array([78]), np.array([3], np.uint8),
                     np.zeros((1, 4), np.int32), np.array([5.0]), np.zeros((1, len(OUTLINE_MOMENTS))))
    assert splitter.split(None, 0, 0, one_ball, 3, (elbow, hip)) == 1
    assert np.allclose(pixels[0, 0, elbow], [300.2, 200.1]) and np.isnan(pixels[0, 0, hip]).all()
    assert flags[0, 0, elbow] == 0 and flags[0, 0, hip] == MERGED
    # Given already, the blob is no one else's. With the hip in front instead, it is the hip's.
    assert splitter.split(None, 0, 0, one_ball, 3, (elbow, hip)) == 0
    pixels[0, 0, elbow] = np.nan
    depth[0, 0, hip] = 2800.0
    assert splitter.split(None, 0, 0, one_ball, 3, (elbow, hip)) == 1
    assert np.isfinite(pixels[0, 0, hip]).all() and np.isnan(pixels[0, 0, elbow]).all()
    # The hidden ball's joint, followed onto the blob, gives it up to the ball in front.
    depth[0, 0, hip] = 3200.0
    assert splitter.split(None, 0, 0, one_ball, 3, (elbow, hip)) == 1
    assert np.allclose(pixels[0, 0, elbow], [300.2, 200.1]) and np.isnan(pixels[0, 0, hip]).all()
    # The hip hidden from every camera but this one, placed from the frames around (its twin known): a ball's
    # size nearer than the elbow is too little to go by; further, the blob the elbow was named on is the hip's.
    guessed[0, hip] = True
    depth[0, 0, hip] = 2960.0
    assert splitter.split(None, 0, 0, one_ball, 3, (elbow, hip)) == 0
    depth[0, 0, hip] = 2900.0
    assert splitter.split(None, 0, 0, one_ball, 3, (elbow, hip)) == 1
    assert np.isfinite(pixels[0, 0, hip]).all() and np.isnan(pixels[0, 0, elbow]).all()


def test_a_point_whose_two_views_miss_it_is_dropped_with_their_names():
    """Two views of two balls whose rays pass near each other make a point that neither view's blob lies on:
    over the pairing sweeps every two-view point missed by 3.5 px or more lay 68-346 mm from its ball."""
    from chromocap.core.blobs import OUTLINE_MOMENTS
    from chromocap.core.triangulation import Triangulation
    from chromocap.session.processing import _drop_late_strays
    from tests.core.test_tracking import standing_pose

    count_c, frame_count = 3, 6
    wrist = 2
    pixels = np.full((count_c, frame_count, 12, 2), 100.0)
    per_view = (pixels, np.full((count_c, frame_count, 12), 60.0), np.full((count_c, frame_count, 12), 5.0),
                pixels.copy(), np.full((count_c, frame_count, 12, len(OUTLINE_MOMENTS)), np.nan))
    points = np.repeat(standing_pose()[None], frame_count, axis=0)
    views = np.ones((frame_count, 12, count_c), bool)
    views[:, wrist, 2] = False  # the wrist seen by two cameras
    none = np.zeros((count_c, frame_count, 12), bool)

    def dropped(typical: float, wrist_miss: float, corrected: np.ndarray = none) -> np.ndarray:
        pixels[:] = 100.0
        errors = np.full((frame_count, 12), typical)
        errors[:, wrist] = 3.0  # a ball partly hidden in one view
        errors[3, wrist] = wrist_miss  # the wrist's two views in frame 3 saw two balls
        solved = Triangulation(points.reshape(-1, 3), errors.reshape(-1), views.reshape(-1, count_c))
        return ~np.isfinite(_drop_late_strays(per_view, solved, corrected).points.reshape(frame_count, 12, 3)).all(-1)

    gone = dropped(0.3, 9.0)
    assert gone.sum() == 1 and gone[3, wrist]
    assert np.isnan(pixels[:2, 3, wrist]).all() and np.isfinite(pixels[:2, 2, wrist]).all()
    # A looser calibration misses every point by more: there, only five times its typical miss tells.
    assert not dropped(1.6, 7.0).any() and dropped(1.6, 12.0)[3, wrist]
    # Named by hand, the views stay, and so does their point.
    corrected = none.copy()
    corrected[0, 3, wrist] = True
    assert not dropped(0.3, 9.0, corrected).any()


def test_a_camera_too_dark_to_show_a_ball_is_named(demo_session, tmp_path):
    """Camera 2 filmed at a fifth of the exposure: none of its balls passes the gates. The take still
    processes from the other two, and a warning names the camera and the gates to lower."""
    import shutil

    from chromocap.session.session import load_session
    from chromocap.session.video import open_capture, write_video

    folder = tmp_path / "dark"
    shutil.copytree(demo_session.folder, folder)
    capture = open_capture(folder / "cam2.avi")
    frames = []
    while (read := capture.read())[0]:
        frames.append((read[1] * 0.2).astype(np.uint8))
    capture.release()
    write_video(folder / "cam2.avi", frames, demo_session.fps)
    result = process_session(open_session(load_session(folder)), use_processes=False)
    blind = [w for w in result.warnings if w.startswith("detection:")]
    assert len(blind) == 1 and "cam2 found no coloured ball" in blind[0] and "min_value 50" in blind[0]
    assert not np.isfinite(result.cameras[1].points).any()
    assert np.isfinite(result.track.joints).all(axis=-1).mean() > 0.5  # where the other two cameras both see a joint
    right = process_session(open_session(demo_session), use_processes=False)
    assert not [w for w in right.warnings if w.startswith("detection:")]


def _with_camera_exposed(demo_session, folder, camera: str, gain: float):
    """A copy of the demo session in `folder` whose `camera` filmed at `gain` times the exposure, loaded."""
    import shutil

    from chromocap.session.session import load_session
    from chromocap.session.video import open_capture, write_video

    shutil.copytree(demo_session.folder, folder)
    capture = open_capture(folder / f"{camera}.avi")
    frames = []
    while (read := capture.read())[0]:
        frames.append((read[1] * gain).astype(np.uint8))
    capture.release()
    write_video(folder / f"{camera}.avi", frames, demo_session.fps)
    return load_session(folder)


def test_a_dim_camera_has_its_gates_lowered_and_finds_its_balls(demo_session, tmp_path, monkeypatch, report):
    """Camera 2 filmed at 0.45 of the exposure shows its balls at about 80 of 255: the session's gates leave a
    third of each ball's disk or less, and small or partly hidden balls nothing. Its gates are lowered for it,
    its balls are found as in the other cameras, and a note names the camera and the gates it got."""
    from chromocap.core import colour
    from chromocap.core.skeleton import COLOURS, JOINTS
    from chromocap.session.demo import GroundTruth
    from chromocap.session.preview import Previewer, PreviewRequest
    from chromocap.session.results import load_outputs, write_outputs
    from tests.evaluation import score

    session = _with_camera_exposed(demo_session, tmp_path / "dim", "cam2", 0.45)
    truth = GroundTruth.load(session.folder)
    colours = np.array([COLOURS.index(session.markers[j]) + 1 for j in JOINTS])
    index = [c.name for c in session.cameras].index("cam2")
    visible = truth.visible[index] >= 0.5

    def found_in_dim_camera(result) -> float:
        return float((np.linalg.norm(result.cameras[index].points - truth.pixels[index], axis=-1)[visible] <= 6).mean())

    result = process_session(open_session(session), use_processes=False)
    scored = score(result, truth, colours)
    notes = [w for w in result.warnings if "dim" in w]
    assert len(notes) == 1 and "'cam2'" in notes[0] and "min_value 2" in notes[0], result.warnings
    assert found_in_dim_camera(result) >= 0.97
    assert scored.label_accuracy >= 0.995 and scored.recall >= 0.97 and scored.rms_mm <= 3.0
    # The preview lowers the camera's gates too, and shows the processed names on its blobs, as saved and loaded.
    opened = open_session(session)
    write_outputs(result, session, tmp_path / "out")
    loaded = load_outputs(session, opened.frame_counts, tmp_path / "out")
    assert loaded.gates == result.gates and loaded.gates[index].min_value < session.detection.min_value
    assert loaded.gates[0] == session.detection
    previewer = Previewer(session, opened.cameras)
    previewer.result = loaded
    for frame in (5, 40, 80):
        view = previewer.analyse(PreviewRequest(frame, frame, session.offsets, session.detection)).cameras[index]
        named = np.isfinite(result.cameras[index].points[frame, :, 0])
        assert np.array_equal(view.labels >= 0, named) and named.sum() >= 6
    previewer.close()
    monkeypatch.setattr(colour, "DIM_SHARE", 0.0)  # the session's gates kept
    kept = process_session(open_session(session), use_processes=False)
    assert found_in_dim_camera(kept) < 0.6 and not [w for w in kept.warnings if "dim" in w]
    report(f"camera at 0.45 exposure: {100 * found_in_dim_camera(result):.1f} % of its visible balls found "
           f"(gates lowered), {100 * found_in_dim_camera(kept):.1f} % (gates kept); take: {scored.summary()}")


def test_a_markers_table_that_gives_the_shoulders_each_others_colours_is_called_wrong(demo_session, tmp_path):
    """The actor wears red on the left shoulder and cyan on the right; a session.toml that says the opposite
    names every frame's shoulders the other way round, a trunk no human has: a warning says so."""
    import shutil

    from chromocap.session.session import load_session

    folder = tmp_path / "typo"
    shutil.copytree(demo_session.folder, folder)
    toml = (folder / "session.toml").read_text()
    assert 'LSHO = "red"' in toml and 'RSHO = "cyan"' in toml
    exchanged = toml.replace('LSHO = "red"', 'LSHO = "@"').replace('RSHO = "cyan"', 'RSHO = "red"')
    (folder / "session.toml").write_text(exchanged.replace('LSHO = "@"', 'LSHO = "cyan"'))
    result = process_session(open_session(load_session(folder)), use_processes=False)
    lines = [w for w in result.warnings if w.startswith("labels:")]
    assert len(lines) == 1 and "[markers]" in lines[0]
    right = process_session(open_session(demo_session), use_processes=False)
    assert not [w for w in right.warnings if w.startswith("labels:")]
