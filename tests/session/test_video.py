"""Video sources: frames at any index, and clear errors for bad files."""

from __future__ import annotations

import numpy as np
import pytest

from chromocap.errors import VideoError
from chromocap.session.video import SessionVideos, VideoSource, write_video


def numbered_frames(count):
    for i in range(count):
        frame = np.zeros((48, 64, 3), np.uint8)
        frame[:, : 2 * i + 2] = 200  # the bright band's width tells the frame number
        yield frame


def band(frame) -> int:
    return int((frame[24, :, 0] > 100).sum()) // 2 - 1


def test_random_and_sequential_access(tmp_path):
    path = tmp_path / "v.avi"
    assert write_video(path, numbered_frames(20), 30.0) == 20
    with VideoSource(path) as video:
        assert video.frame_count == 20 and video.size == (64, 48)
        assert [band(video.read(i)) for i in (5, 6, 2, 19, 0)] == [5, 6, 2, 19, 0]
        assert video.read(20) is None and video.read(-1) is None
        assert [i for i, _ in video.frames(15)] == [15, 16, 17, 18, 19]
        assert all(band(f) == i for i, f in video.frames(3))


def test_frames_decoded_into_a_ring_are_the_same_frames(tmp_path):
    path = tmp_path / "v.avi"
    write_video(path, numbered_frames(20), 30.0)
    with VideoSource(path) as video:
        fresh = [(i, f.copy()) for i, f in video.frames(2)]
        ring = [(i, f, f.copy()) for i, f in video.frames(2, reuse=4)]  # each copied as it comes
    assert [i for i, _, _ in ring] == [i for i, _ in fresh]
    assert all(np.array_equal(seen, f) for (_, _, seen), (_, f) in zip(ring, fresh, strict=True))
    assert len({id(f) for _, f, _ in ring}) == 4  # four arrays, each filled again every fourth frame
    assert all(ring[k][1] is ring[k + 4][1] for k in range(len(ring) - 4))


def test_missing_and_corrupt_videos(tmp_path):
    with pytest.raises(VideoError, match="not found"):
        VideoSource(tmp_path / "none.avi")
    junk = tmp_path / "junk.avi"
    junk.write_bytes(b"RIFF" + bytes(range(256)) * 40)
    with pytest.raises(VideoError) as caught:
        VideoSource(junk)
    assert "junk.avi" in str(caught.value)


def test_session_frames_follow_the_offsets(tmp_path):
    paths = []
    for name in ("a", "b", "c"):
        paths.append(tmp_path / f"{name}.avi")
        write_video(paths[-1], numbered_frames(20), 30.0)
    with SessionVideos(paths, [0, 5, -3], 30.0) as videos:
        assert videos.frame_count == 23
        first = videos.frame(0)
        assert band(first[0]) == 0 and band(first[1]) == 5 and first[2] is None
        assert [band(f) if f is not None else None for f in videos.frame(16)] == [16, None, 13]
        last = videos.frame(22)
        assert last[0] is None and last[1] is None and band(last[2]) == 19
        assert videos.frame(23) == [None, None, None]


def test_session_videos_report_the_bad_file(tmp_path):
    good = tmp_path / "good.avi"
    write_video(good, numbered_frames(3), 30.0)
    with pytest.raises(VideoError, match="missing.avi"):
        SessionVideos([good, tmp_path / "missing.avi"], [0, 0], 30.0)


def test_image_folder_is_a_recording(tmp_path):
    import cv2

    folder = tmp_path / "cam"
    folder.mkdir()
    for i, frame in enumerate(numbered_frames(12)):
        cv2.imwrite(str(folder / f"frame_{i}.png"), frame)  # frame_10 must follow frame_9
    (folder / "notes.txt").write_text("not a frame")
    with VideoSource(folder) as video:
        assert video.frame_count == 12 and video.size == (64, 48)
        assert [band(video.read(i)) for i in (10, 2, 11)] == [10, 2, 11]
        assert [i for i, _ in video.frames(9)] == [9, 10, 11]
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(VideoError, match="no images"):
        VideoSource(empty)


def test_a_recording_cut_short_counts_the_frames_that_decode(tmp_path):
    path = tmp_path / "v.avi"
    write_video(path, numbered_frames(40), 30.0)
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    with VideoSource(path) as video:
        assert video.header_frame_count == 40 and 15 <= video.frame_count < 20
        assert video.truncated
        last = video.frame_count - 1
        assert band(video.read(last)) == last and video.read(last + 1) is None
        assert [i for i, _ in video.frames(last - 1)] == [last - 1, last]
        (problem,) = video.problems()
        assert "v.avi" in problem and "40 frames" in problem and f"only {video.frame_count} decode" in problem


def test_a_whole_avi_whose_last_frame_is_damaged_reports_it(tmp_path):
    """An AVI as long as its header says holds every frame its index lists: a damaged one among them
    (here the last) is read as undecodable and reported, not taken for the end of the recording."""
    path = tmp_path / "v.avi"
    write_video(path, numbered_frames(12), 30.0)
    data = bytearray(path.read_bytes())
    last_image = data.rindex(b"\xff\xd8\xff")
    data[last_image:last_image + 600] = bytes(600)
    path.write_bytes(bytes(data))
    with VideoSource(path) as video:
        assert video.frame_count == 12 and not video.truncated
        assert [i for i, _ in video.frames(9)] == [9, 10]
        assert video.unreadable == [11]
        (problem,) = video.problems()
        assert "1 frames could not be decoded" in problem and "video frame 11" in problem


def test_a_frame_that_fails_to_decode_is_skipped_and_reported(tmp_path):
    import cv2

    folder = tmp_path / "cam"
    folder.mkdir()
    for i, frame in enumerate(numbered_frames(8)):
        cv2.imwrite(str(folder / f"{i:03d}.png"), frame)
    (folder / "004.png").write_bytes(b"not a png")
    with VideoSource(folder) as video:
        assert [i for i, _ in video.frames()] == [0, 1, 2, 3, 5, 6, 7]
        assert video.unreadable == [4]
        assert "1 frames could not be decoded (first at video frame 4)" in video.problems()[0]
