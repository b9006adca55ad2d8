"""`chromocap capture`: live recording from simulated cameras, files, faults and the session it leaves."""

from __future__ import annotations

import _thread
import csv
import threading
import tomllib

import numpy as np
import pytest

from chromocap.cli import main
from chromocap.errors import UsageError
from chromocap.session.capture import offsets_from_timestamps
from chromocap.session.sources import parse_source
from chromocap.session.video import (
    TimedRecording,
    VideoSource,
    frame_slots,
    read_timestamps,
    timestamps_path,
    write_video,
)


def recorded(folder, name):
    """(video frames that decode, timestamps) of one recorded camera."""
    with VideoSource(folder / f"{name}.avi") as video:
        decoded = sum(1 for _ in video.frames())
    return decoded, read_timestamps(timestamps_path(folder / f"{name}.avi"))


def median_reprojection(folder):
    with open(folder / "out" / "quality.csv") as handle:
        errors = [float(r["reprojection_px"]) for r in csv.DictReader(handle) if r["status"] == "measured"]
    return float(np.median(errors)), len(errors)


def test_a_first_frame_delivered_late_does_not_put_its_camera_a_frame_off():
    """Seen in the full test run: the third camera's first frame reached its reader 0.8 periods late, and an
    offset read from first frames alone put every frame of that camera one session frame late."""
    on_time = np.arange(60) / 30 + 0.002
    late_first = on_time.copy()
    late_first[0] += 0.8 / 30
    shifted = on_time[10:]  # a camera that started ten frames late
    assert offsets_from_timestamps([on_time, late_first, shifted], 30.0) == (0, 0, -10)


def test_sources_are_parsed_and_bad_ones_named():
    sim = parse_source("sim:2?drop=0.05&jitter=4&start=1.5&die=3")
    assert sim.kind == "sim" and sim.sim.camera == 2 and sim.sim.drop == 0.05
    assert (sim.sim.jitter_ms, sim.sim.start_s, sim.sim.die_s) == (4.0, 1.5, 3.0)
    assert parse_source("0").target == 0 and parse_source("/dev/video2").kind == "device"
    assert parse_source("rtsp://10.0.0.5/stream").kind == "stream" and parse_source("take.avi").kind == "file"
    for bad, words in (("sim:7", "cameras 1 to 3"), ("sim:1?dorp=0.1", "unknown option 'dorp'"),
                       ("sim:1?drop=x", "drop must be a number"), ("sim:1?drop=1.5", "below 1"),
                       ("sim:1?die=-2", "zero or more")):
        with pytest.raises(UsageError, match=words):
            parse_source(bad)


def test_frame_slots_leave_dropped_periods_empty(tmp_path):
    times = np.array([0.0, 1, 2, 4, 5, 8]) / 30 + np.array([0, 3, -2, 4, 0, 1]) * 1e-3  # jitter of a few ms
    slots = frame_slots(times, 30.0)
    assert slots.tolist() == [0, 1, 2, 4, 5, 8]
    assert frame_slots(np.array([0.0, 0.02, 0.03]), 30.0).tolist() == [0, 1, 2]  # never two in one period
    frames = [np.full((8, 8, 3), 40 * i, np.uint8) for i in range(6)]
    write_video(tmp_path / "c.avi", frames, 30.0, quality=100)
    with TimedRecording(VideoSource(tmp_path / "c.avi"), slots) as timed:
        assert timed.frame_count == 9 and timed.dropped == 3
        assert timed.read(3) is None and abs(int(timed.read(4)[0, 0, 0]) - 120) <= 2
        assert [s for s, _ in timed.frames(3)] == [4, 5, 8]


def test_capture_with_a_dropping_and_a_dying_camera_then_process(tmp_path, capsys, report):
    folder = tmp_path / "D"
    code = main(["capture", str(folder), "--camera", "sim:1", "--camera", "sim:2?drop=0.05",
                 "--camera", "sim:3?die=2.5", "--seconds", "5"])
    out, err = capsys.readouterr()
    assert code == 0, err
    assert "cam3 (sim:3?die=2.5) stopped delivering at 2.5 s" in err
    assert "STOPPED delivering at 2.5 s" in out and out.count("STOPPED") == 1
    counts = {}
    for name in ("cam1", "cam2", "cam3"):
        decoded, times = recorded(folder, name)
        assert decoded == len(times) > 0  # every delivered frame written, one row each
        assert np.all(np.diff(times) > 0)
        counts[name] = decoded
    assert 130 <= counts["cam1"] <= 151 and counts["cam2"] < 0.99 * 151 and 60 <= counts["cam3"] <= 76
    session = tomllib.loads((folder / "session.toml").read_text())
    # The cameras start together; on a busy machine a reader can miss its camera's first frames (as a
    # driver drops them: two, with the suite run beside two other processes on two cores), and the offset
    # then says so from the timestamps.
    times = [recorded(folder, name)[1] for name in ("cam1", "cam2", "cam3")]
    offsets = [c["offset"] for c in session["cameras"]]
    assert offsets == list(offsets_from_timestamps(times, 30.0)) and all(abs(o) <= 2 for o in offsets)
    assert (folder / "calibration.toml").exists() and (folder / "capture.txt").exists()
    assert main(["process", str(folder)]) == 0
    capsys.readouterr()
    median, measured = median_reprojection(folder)
    assert median <= 1.0 and measured > 600
    report(f"capture: frames {counts}; median reprojection {median:.3f} px over {measured} joint-frames")


def test_offsets_come_from_the_timestamps_of_late_starters(tmp_path, capsys):
    folder = tmp_path / "late"
    code = main(["capture", str(folder), "--camera", "sim:1?start=0.5", "--camera", "sim:2?jitter=6",
                 "--camera", "sim:3?start=1.2", "--seconds", "3.5"])
    assert code == 0, capsys.readouterr().err
    session = tomllib.loads((folder / "session.toml").read_text())
    # Session frame 0 is cam1's first frame at 0.5 s: cam2 had been filming 15 frames, cam3 starts 21 later.
    # On a busy machine a reader can miss its camera's first frame (as a driver drops it): the offsets then
    # follow the timestamps of the first frames kept, a frame off the plan.
    offsets = [c["offset"] for c in session["cameras"]]
    times = [recorded(folder, name)[1] for name in ("cam1", "cam2", "cam3")]
    assert offsets == list(offsets_from_timestamps(times, 30.0))
    assert all(abs(got - planned) <= 1 for got, planned in zip(offsets, [0, 15, -21], strict=True))
    assert main(["process", str(folder)]) == 0
    capsys.readouterr()
    median, _ = median_reprojection(folder)
    assert median <= 1.0


def test_a_source_that_cannot_be_opened_is_named_and_nothing_is_written(tmp_path, capsys):
    folder = tmp_path / "never"
    code = main(["capture", str(folder), "--camera", "sim:1", "--camera", str(tmp_path / "no-such.avi")])
    err = capsys.readouterr().err
    assert code == 2 and "no-such.avi" in err and "Traceback" not in err and len(err.strip().splitlines()) <= 3
    assert not folder.exists()
    assert main(["capture", str(folder), "--camera", "sim:1?jiter=3"]) == 2
    assert "unknown option 'jiter'" in capsys.readouterr().err
    assert main(["capture", str(folder), "--camera", "rtsp://127.0.0.1:9/none"]) == 2
    assert "rtsp://127.0.0.1:9/none: cannot open this stream" in capsys.readouterr().err
    assert not folder.exists()


def test_two_sources_of_different_sizes_each_keep_their_own(tmp_path, capsys):
    small = tmp_path / "small.avi"
    write_video(small, (np.full((240, 320, 3), 30 + i, np.uint8) for i in range(20)), 30.0)
    folder = tmp_path / "mixed"
    assert main(["capture", str(folder), "--camera", "sim:1", "--camera", str(small), "--seconds", "1.5"]) == 0
    out = capsys.readouterr().out
    with VideoSource(folder / "cam1.avi") as a, VideoSource(folder / "cam2.avi") as b:
        assert a.size == (640, 480) and b.size == (320, 240)
    decoded, times = recorded(folder, "cam2")
    assert decoded == len(times) == 20  # the file played out live and then stopped delivering
    assert "STOPPED delivering" in out and "no calibration given" in out


def test_ctrl_c_closes_every_file_and_writes_the_session(tmp_path, capsys):
    folder = tmp_path / "interrupted"
    timer = threading.Timer(2.0, _thread.interrupt_main)
    timer.start()
    try:
        code = main(["capture", str(folder), "--camera", "sim:1", "--camera", "sim:2"])
    finally:
        timer.cancel()
    out = capsys.readouterr().out
    assert code == 0 and "stopped by Ctrl+C" in out
    for name in ("cam1", "cam2"):
        decoded, times = recorded(folder, name)
        assert decoded == len(times) > 20
    assert (folder / "session.toml").exists()


def test_a_filling_disk_stops_the_take_cleanly(tmp_path, capsys, monkeypatch):
    import chromocap.session.capture as capture

    calls = []

    def filling(folder):
        calls.append(folder)
        return capture.MIN_FREE_BYTES * (10 if len(calls) < 3 else 0.5)

    monkeypatch.setattr(capture, "free_bytes", filling)
    folder = tmp_path / "full"
    assert main(["capture", str(folder), "--camera", "sim:1", "--camera", "sim:3", "--seconds", "20"]) == 0
    out = capsys.readouterr().out
    assert "the disk is nearly full" in out
    for name in ("cam1", "cam2"):  # named by their place on the command line
        decoded, times = recorded(folder, name)  # closed properly: every frame decodes
        assert decoded == len(times) > 10 and times[-1] < 5.0
    assert (folder / "session.toml").exists()


def test_capture_refuses_a_folder_that_holds_a_session(demo_session, capsys):
    before = (demo_session.folder / "session.toml").read_text()
    assert main(["capture", str(demo_session.folder), "--camera", "sim:1", "--seconds", "1"]) == 2
    assert "a session is already here" in capsys.readouterr().err
    assert (demo_session.folder / "session.toml").read_text() == before


def test_a_frame_size_is_width_by_height(tmp_path, capsys):
    from chromocap.session.capture import parse_size

    assert parse_size(" 1280 x 720 ") == (1280, 720) and parse_size(None) is None
    assert main(["capture", str(tmp_path / "s"), "--camera", "sim:1", "--size", "640"]) == 2
    assert "--size must be WIDTHxHEIGHT in pixels" in capsys.readouterr().err
    assert not (tmp_path / "s").exists()
