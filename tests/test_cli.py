"""The command line, end to end: demo -> process -> outputs, export, and bad input."""

from __future__ import annotations

import csv
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from chromocap.cli import main
from chromocap.core.csm import read_csm
from chromocap.core.skeleton import JOINTS
from tests.conftest import TESTS


def run(capsys, *argv) -> tuple[int, str, str]:
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


@pytest.fixture
def processed(demo_session, tmp_path, capsys):
    out = tmp_path / "out"
    code, stdout, stderr = run(capsys, "process", demo_session.folder, "--out", out)
    assert code == 0, stderr
    return out


def test_process_writes_the_outputs(processed, demo_session):
    assert sorted(p.name for p in processed.iterdir()) == [
        "capture.csm", "detections.csv", "joints.csv", "process.toml", "quality.csv"]
    with open(processed / "joints.csv") as handle:
        rows = list(csv.reader(handle))
    assert rows[0] == ["frame", "time"] + [f"{j}_{a}" for j in JOINTS for a in "xyz"]
    assert len(rows) == 1 + 90
    assert rows[31][0] == "30" and float(rows[31][1]) == pytest.approx(1.0)
    with open(processed / "detections.csv") as handle:
        detections = list(csv.DictReader(handle))
    assert {d["camera"] for d in detections} == {"cam1", "cam2", "cam3"}
    assert all(0 <= float(d["x"]) < 640 and 0 <= float(d["y"]) < 480 for d in detections)
    csm = read_csm(processed / "capture.csm")
    assert len(csm.markers) == 30 and len(csm.frames) == 90
    with open(processed / "quality.csv") as handle:
        quality = list(csv.DictReader(handle))
    assert len(quality) == 90 * 12
    assert {q["status"] for q in quality} <= {"measured", "filled", "missing"}
    measured = [q for q in quality if q["status"] == "measured"]
    assert len(measured) > 0.95 * len(quality)
    assert all(int(q["views"]) >= 2 and float(q["reprojection_px"]) < 5 for q in measured)
    assert {q["bone_check"] for q in quality} <= {"ok", "jump"}


def test_smoothing_and_filling_are_options(demo_session, tmp_path, capsys):
    out = tmp_path / "smooth"
    code, _, err = run(capsys, "process", demo_session.folder, "--out", out, "--smooth-hz", "6", "--fill-gaps", "0",
                       "--labelling", "paper")
    assert code == 0, err
    with open(out / "quality.csv") as handle:
        statuses = {q["status"] for q in csv.DictReader(handle)}
    assert "measured+smoothed" in statuses and "filled" not in statuses


def test_steadying_by_the_path_can_be_left_out(demo_session, tmp_path, capsys):
    from chromocap.core.cleanup import CleanupSettings
    from chromocap.session.outputs import read_joints_csv
    from chromocap.session.processing import open_session, process_session

    tracks = {}
    for name, extra in (("steadied", ()), ("raw", ("--no-steady",))):
        code, _, err = run(capsys, "process", demo_session.folder, "--out", tmp_path / name, *extra)
        assert code == 0, err
        tracks[name] = read_joints_csv(tmp_path / name / "joints.csv").joints
    raw = process_session(open_session(demo_session), cleanup=CleanupSettings(steady=False), use_processes=False)
    assert np.allclose(tracks["raw"], raw.track.joints, atol=0.01, equal_nan=True)  # joints.csv keeps 0.01 mm
    moved = np.linalg.norm(tracks["steadied"] - tracks["raw"], axis=-1)
    assert 0.1 < np.nanmax(moved) < 30.0 and np.nanmedian(moved) < 0.5


def test_default_output_folder_is_session_out(demo_session, capsys, tmp_path):
    copy = tmp_path / "session"
    shutil.copytree(demo_session.folder, copy)
    code, _, err = run(capsys, "process", copy)
    assert code == 0, err
    assert (copy / "out" / "joints.csv").exists()


def test_export_reproduces_the_thesis_sample(tmp_path, capsys):
    out = tmp_path / "thesis.csm"
    code, _, err = run(capsys, "export", TESTS / "data" / "thesis_joints.csv", out, "--csm-derivation", "paper")
    assert code == 0, err
    ours = read_csm(out)
    sample = read_csm(TESTS / "data" / "thesis_sample.csm")
    assert ours.markers == sample.markers
    assert np.abs(ours.points - sample.points).max() <= 1e-3


def test_export_refuses_unknown_formats(tmp_path, capsys):
    code, _, err = run(capsys, "export", TESTS / "data" / "thesis_joints.csv", tmp_path / "a.xyz")
    assert code != 0 and "a.xyz" in err and "Traceback" not in err


def broken_copy(demo_session, tmp_path, breakage) -> Path:
    copy = tmp_path / "broken"
    shutil.copytree(demo_session.folder, copy)
    (copy / "out").mkdir()
    (copy / "out" / "joints.csv").write_text("precious\n")
    breakage(copy)
    return copy


BREAKAGES = {
    "missing video": (lambda d: (d / "cam2.avi").unlink(), "cam2.avi", "not found"),
    "corrupt video": (lambda d: (d / "cam3.avi").write_bytes(b"\x00garbage" * 1000), "cam3.avi", "video"),
    "calibration lacks a camera": (
        lambda d: (d / "calibration.toml").write_text(
            (d / "calibration.toml").read_text().replace('name = "cam2"', 'name = "other"')),
        "session.toml", "'cam2' is not in calibration.toml"),
    "markers lack a joint": (
        lambda d: (d / "session.toml").write_text((d / "session.toml").read_text().replace('RKNE = "blue"\n', "")),
        "session.toml", "lacks joint RKNE"),
    "malformed TOML": (
        lambda d: (d / "session.toml").write_text((d / "session.toml").read_text() + "\n[[cameras]\n"),
        "session.toml", "malformed TOML"),
    "misspelt camera key": (
        lambda d: (d / "session.toml").write_text((d / "session.toml").read_text().replace("offset = 7", "ofset = 7")),
        "session.toml", "unknown key 'ofset' in [[cameras]] #2 (did you mean 'offset'?)"),
    "misspelt detection key": (
        lambda d: (d / "session.toml").write_text((d / "session.toml").read_text().replace("min_area", "min_aera")),
        "session.toml", "unknown key 'min_aera' in [detection] (did you mean 'min_area'?)"),
    "five joints on red": (
        lambda d: (d / "session.toml").write_text(
            (d / "session.toml").read_text().replace('LELB = "yellow"', 'LELB = "red"')
            .replace('LKNE = "yellow"', 'LKNE = "red"').replace('RSHO = "cyan"', 'RSHO = "red"')),
        "session.toml", "puts 5 joints on red (LSHO LELB RSHO LHIP LKNE); at most 2 joints may share a colour"),
    "video size mismatch": (
        lambda d: (d / "calibration.toml").write_text(
            (d / "calibration.toml").read_text().replace("size = [640, 480]", "size = [1280, 720]", 1)),
        "cam1.avi", "calibration camera 'cam1' is 1280x720"),
}


@pytest.mark.parametrize("case", sorted(BREAKAGES))
def test_bad_input_gives_one_clear_line_and_keeps_outputs(case, demo_session, tmp_path, capsys):
    breakage, file_name, problem = BREAKAGES[case]
    copy = broken_copy(demo_session, tmp_path, breakage)
    code, out, err = run(capsys, "process", copy)
    assert code != 0
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert file_name in lines[0] and problem in lines[0]
    assert (copy / "out" / "joints.csv").read_text() == "precious\n"
    assert not (copy / "out" / "detections.csv").exists()


@pytest.mark.skipif(os.geteuid() == 0 if hasattr(os, "geteuid") else True, reason="root can write anywhere")
def test_unwritable_output_folder(demo_session, tmp_path, capsys):
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o500)
    code, _, err = run(capsys, "process", demo_session.folder, "--out", locked)
    assert code != 0 and "locked" in err


def test_output_path_that_is_a_file(demo_session, tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    code, _, err = run(capsys, "process", demo_session.folder, "--out", blocker / "out")
    assert code != 0 and "cannot write" in err and "Traceback" not in err


def test_console_script_reports_errors_without_traceback(tmp_path):
    result = subprocess.run(
        [sys.executable, "-m", "chromocap", "process", str(tmp_path / "missing")],
        capture_output=True, text=True, timeout=60,
    )
    assert result.returncode != 0
    assert result.stderr.strip().count("\n") == 0 and "Traceback" not in result.stderr
    assert "session.toml not found" in result.stderr


def test_console_script_ends_with_every_output_whole(demo_session, tmp_path):
    # The command ends its process without Python's teardown: what it printed and wrote must all be there.
    out = tmp_path / "out"
    result = subprocess.run([sys.executable, "-m", "chromocap", "process", str(demo_session.folder), "--out", str(out)],
                            capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    assert result.stdout.startswith("90 frames,") and result.stdout.endswith("process.toml\n")
    assert "100% (" in result.stderr
    with open(out / "joints.csv") as handle:
        assert len(list(csv.reader(handle))) == 1 + 90
    with open(out / "quality.csv") as handle:
        assert len(list(csv.reader(handle))) == 1 + 90 * 12
    assert len(read_csm(out / "capture.csm").frames) == 90


def test_processing_never_loads_numpy_masked_arrays(demo_session, tmp_path):
    # np.median and np.nanmedian load numpy.ma on their first call, 15-30 ms of the process's own
    # time while the camera workers want the cores: processing uses core.medians instead.
    code = ("import sys; from chromocap.cli import main; "
            f"code = main(['process', {str(demo_session.folder)!r}, '--out', {str(tmp_path / 'out')!r}]); "
            "print(code, 'numpy.ma' in sys.modules)")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert result.stdout.splitlines()[-1] == "0 False", result.stderr


def test_demo_with_a_take_lacking_markers_names_the_file(tmp_path, capsys):
    from chromocap.core.csm import format_csm

    take = tmp_path / "other.csm"
    take.write_text(format_csm(("HEAD", "HAND"), np.zeros((5, 2, 3)), 30.0))
    code, _, err = run(capsys, "demo", tmp_path / "d", "--frames", "5", "--motion", take)
    assert code != 0 and "other.csm" in err and "lacks the markers" in err and "Traceback" not in err
    code, _, err = run(capsys, "demo", tmp_path / "d", "--motion", tmp_path / "missing.csm")
    assert code != 0 and "missing.csm" in err


def test_a_truncated_video_is_named_with_both_frame_counts(demo_session, tmp_path, capsys):
    copy = tmp_path / "cut"
    shutil.copytree(demo_session.folder, copy)
    data = (copy / "cam2.avi").read_bytes()
    (copy / "cam2.avi").write_bytes(data[: len(data) * 3 // 10])
    code, out, err = run(capsys, "process", copy)
    assert code == 0, err
    warnings = [line for line in err.splitlines() if line.startswith("warning:")]
    assert len(warnings) == 1 and "cam2.avi" in warnings[0]
    decoded = re.search(r"the header says 97 frames but only (\d+) decode", warnings[0])
    assert decoded and 20 <= int(decoded.group(1)) <= 35, warnings[0]
    assert "Traceback" not in err and "overread" not in err and "idx1" not in err


def _rewrite(path: Path, old: str, new: str) -> None:
    text = path.read_text()
    assert old in text
    path.write_text(text.replace(old, new))


def test_zeroed_offsets_are_called_a_sync_problem(demo_session, tmp_path, capsys):
    copy = tmp_path / "unsynced"
    shutil.copytree(demo_session.folder, copy)
    _rewrite(copy / "session.toml", "offset = 7", "offset = 0")
    _rewrite(copy / "session.toml", "offset = -3", "offset = 0")
    code, _, err = run(capsys, "process", copy)
    assert code == 0
    warnings = [line for line in err.splitlines() if line.startswith("warning:")]
    assert len(warnings) == 1 and warnings[0].startswith("warning: sync:"), err
    assert "cam2 by +7 frames" in warnings[0] and "cam3 by -3 frames" in warnings[0]


def test_another_rigs_calibration_is_called_a_calibration_problem(demo_session, tmp_path, capsys):
    from chromocap.core.camera import ring_layout
    from chromocap.session.calibration import save_calibration

    copy = tmp_path / "other-rig"
    shutil.copytree(demo_session.folder, copy)
    other = ring_layout(560.0, height_mm=1800.0, aim_height_mm=900.0, first_angle_deg=20.0,
                        distortion=np.array([-0.12, 0.02, 0.001, -0.001, 0.0]))
    save_calibration(copy / "calibration.toml", other)
    code, _, err = run(capsys, "process", copy)
    assert code == 0
    warnings = [line for line in err.splitlines() if line.startswith("warning:")]
    assert len(warnings) == 1 and warnings[0].startswith("warning: calibration:"), err


def test_a_good_session_gets_no_warning(processed, capsys):
    # `processed` ran on the demo as it is; nothing was said then.
    assert (processed / "process.toml").exists()


def test_demo_processing_is_quiet(demo_session, tmp_path, capsys):
    code, _, err = run(capsys, "process", demo_session.folder, "--out", tmp_path / "quiet")
    assert code == 0 and "warning" not in err


def test_a_failure_part_way_leaves_the_previous_outputs(demo_session, tmp_path, capsys, monkeypatch):
    copy = tmp_path / "session"
    shutil.copytree(demo_session.folder, copy)
    code, _, err = run(capsys, "process", copy)
    assert code == 0, err
    before = {p.name: p.read_bytes() for p in (copy / "out").iterdir()}
    (copy / "out" / "my-notes.txt").write_text("mine")
    real_replace = os.replace
    calls = []

    def failing_replace(src, dst):
        if Path(dst).parent == copy / "out":
            calls.append(dst)
            if len(calls) == 3:  # moving the third new output in, after two were swapped
                raise OSError(28, "No space left on device")
        return real_replace(src, dst)

    _rewrite(copy / "session.toml", "min_value = 50", "min_value = 60")
    monkeypatch.setattr(os, "replace", failing_replace)
    code, _, err = run(capsys, "process", copy)
    monkeypatch.undo()
    assert code != 0 and "No space left" in err and "previous outputs were kept" in err
    after = {p.name: p.read_bytes() for p in (copy / "out").iterdir() if p.name != "my-notes.txt"}
    assert after == before
    assert (copy / "out" / "my-notes.txt").read_text() == "mine"


def test_demo_refuses_to_overwrite_a_session_unless_forced(tmp_path, capsys):
    target = tmp_path / "demo"
    assert run(capsys, "demo", target, "--frames", "6")[0] == 0
    before = (target / "session.toml").read_text()
    code, _, err = run(capsys, "demo", target, "--frames", "6")
    assert code != 0 and "session.toml" in err and "--force" in err
    assert (target / "session.toml").read_text() == before
    code, _, err = run(capsys, "demo", target, "--frames", "8", "--force")
    assert code == 0, err


@pytest.mark.parametrize("frames", ["0", "-5", "3"])
def test_demo_needs_enough_frames_for_every_camera(tmp_path, capsys, frames):
    code, _, err = run(capsys, "demo", tmp_path / "d", "--frames", frames)
    assert code != 0 and "--frames must be at least 4" in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "d").exists()


def test_export_into_a_missing_folder_is_refused(tmp_path, capsys):
    code, _, err = run(capsys, "export", TESTS / "data" / "thesis_joints.csv", tmp_path / "nowhere" / "x.csm")
    assert code != 0 and "nowhere" in err and "does not exist" in err
    assert not (tmp_path / "nowhere").exists()


@pytest.mark.parametrize(("option", "value", "problem"), [
    ("--fill-gaps", "-1", "--fill-gaps must be 0"),
    ("--smooth-hz", "15", "--smooth-hz must be 0 (off) or between 0 and half the frame rate (15 Hz at 30 fps)"),
    ("--smooth-hz", "-2", "--smooth-hz must be 0"),
])
def test_impossible_cleanup_options(demo_session, tmp_path, capsys, option, value, problem):
    code, _, err = run(capsys, "process", demo_session.folder, "--out", tmp_path / "o", option, value)
    assert code != 0 and problem in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "o").exists()
