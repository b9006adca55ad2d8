"""Exchange formats, each read back by a reader no one here wrote: ezc3d (for C3D), trc-data-reader (TRC),
bvh (BVH, with forward kinematics computed here from what it parses), and Blender's own BVH importer.
Chromocap writes C3D through the `c3d` package; ezc3d reads it back."""

from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from chromocap.cli import main
from chromocap.core.csm import read_csm
from chromocap.core.skeleton import JOINTS
from chromocap.session.outputs import read_joints_csv

CSM_FOLDER = Path(__file__).parents[1] / "data" / "csm"
REAL_TAKES = sorted(CSM_FOLDER.glob("*.csm"))
CSM_PRECISION_MM = 0.0005  # CSM files hold three decimals
BVH_JOINT_OF = {"LSHO": "LeftArm", "LELB": "LeftForeArm", "LWRI": "LeftHand", "RSHO": "RightArm",
                "RELB": "RightForeArm", "RWRI": "RightHand", "LHIP": "LeftUpLeg", "LKNE": "LeftLeg",
                "LANK": "LeftFoot", "RHIP": "RightUpLeg", "RKNE": "RightLeg", "RANK": "RightFoot"}
BLENDER_SCRIPT = Path(__file__).with_name("blender_import_bvh.py")


def read_with_ezc3d(path):
    """(first frame, rate, labels, units, points (F, M, 3) NaN where missing) through ezc3d."""
    import ezc3d

    c3d = ezc3d.c3d(str(path))
    point = c3d["parameters"]["POINT"]
    points = np.asarray(c3d["data"]["points"])[:3].transpose(2, 1, 0)
    return (c3d["header"]["points"]["first_frame"] + 1, float(point["RATE"]["value"][0]),
            [label.strip() for label in point["LABELS"]["value"]], point["UNITS"]["value"][0].strip(), points)


def c3d_residuals(path):
    """(F, M) residuals decoded from the bytes as the C3D manual has them (ezc3d reads float-format
    residuals from the wrong byte, pyomeca/ezc3d#386): the low byte of each point's fourth word times
    |POINT:SCALE|, -1 when the word is negative."""
    import ezc3d

    c3d = ezc3d.c3d(str(path))
    point = c3d["parameters"]["POINT"]
    markers, frames = len(point["LABELS"]["value"]), np.asarray(c3d["data"]["points"]).shape[2]
    scale = abs(float(point["SCALE"]["value"][0]))
    start = (int(point["DATA_START"]["value"][0]) - 1) * 512
    words = np.frombuffer(Path(path).read_bytes()[start:start + frames * markers * 16], "<f4").reshape(
        frames, markers, 4)[..., 3].astype(np.int32)
    return np.where(words < 0, -1.0, (words & 0xFF) * scale)


def read_with_trc_library(path):
    from trc import TRCData

    data = TRCData()
    data.load(str(path))
    return data


@pytest.fixture(scope="module")
def processed(demo_session, tmp_path_factory):
    """A processed demo take: out/joints.csv and out/quality.csv."""
    folder = tmp_path_factory.mktemp("exchange") / "session"
    shutil.copytree(demo_session.folder, folder)
    assert main(["process", str(folder)]) == 0
    return folder / "out"


@pytest.mark.parametrize("take", REAL_TAKES, ids=lambda p: p.stem)
def test_every_real_csm_goes_to_c3d_and_trc_and_back_unchanged(take, tmp_path, capsys):
    original = read_csm(take)
    assert main(["export", str(take), str(tmp_path / "t.c3d")]) == 0
    first, rate, labels, units, points = read_with_ezc3d(tmp_path / "t.c3d")
    residuals = c3d_residuals(tmp_path / "t.c3d")
    assert labels == list(original.markers) and units == "mm" and rate == pytest.approx(original.rate)
    assert first == max(original.frames[0], 1)  # C3D counts frames from 1; meshpose.csm starts at 0
    missing = ~np.isfinite(original.points).all(-1)
    assert np.all(residuals[missing] == -1) and np.all(residuals[~missing] >= 0)
    assert np.all(np.isnan(points[missing]))
    assert np.abs(points[~missing] - original.points[~missing]).max() <= CSM_PRECISION_MM

    assert main(["export", str(take), str(tmp_path / "t.trc")]) == 0
    trc = read_with_trc_library(tmp_path / "t.trc")
    assert trc["NumFrames"] == len(original.frames) and trc["Markers"] == list(original.markers)
    assert trc["DataRate"] == pytest.approx(original.rate) and trc["Units"] == "mm"
    for marker in original.markers[:5]:
        column = np.array(trc[marker], dtype=float)
        expected = original.marker(marker)
        seen = np.isfinite(expected).all(-1)
        assert np.abs(column[seen] - expected[seen]).max() <= 1e-5 + CSM_PRECISION_MM

    for there, back in (("t.c3d", "from-c3d.csm"), ("t.trc", "from-trc.csm")):
        assert main(["export", str(tmp_path / there), str(tmp_path / back)]) == 0
        again = read_csm(tmp_path / back)
        shift = 1 if there.endswith(".c3d") and original.frames[0] == 0 else 0
        assert again.markers == original.markers and np.array_equal(again.frames, original.frames + shift)
        assert np.array_equal(np.isfinite(again.points), np.isfinite(original.points))
        assert np.nanmax(np.abs(again.points - original.points)) <= CSM_PRECISION_MM
    capsys.readouterr()


def test_c3d_of_a_take_carries_reprojection_residuals_and_the_csm_marker_set(processed, tmp_path):
    import csv

    assert main(["export", str(processed / "joints.csv"), str(tmp_path / "j.c3d")]) == 0
    first, rate, labels, units, points = read_with_ezc3d(tmp_path / "j.c3d")
    residuals = c3d_residuals(tmp_path / "j.c3d")
    track = read_joints_csv(processed / "joints.csv")
    assert labels == list(JOINTS) and first == track.frames[0] + 1 and rate == pytest.approx(30.0)
    with open(processed / "quality.csv", newline="") as handle:
        quality = {(int(r["frame"]), r["joint"]): r for r in csv.DictReader(handle)}
    checked = 0
    for f, frame in enumerate(track.frames):
        for j, joint in enumerate(JOINTS):
            row = quality[(int(frame), joint)]
            if not np.isfinite(track.joints[f, j]).all():
                assert residuals[f, j] == -1
            elif row["reprojection_px"]:
                assert residuals[f, j] == pytest.approx(float(row["reprojection_px"]), abs=0.011)  # 0.02 px steps
                checked += 1
    assert checked > 500
    assert main(["export", str(processed / "joints.csv"), str(tmp_path / "m.c3d"), "--markers", "csm"]) == 0
    assert len(read_with_ezc3d(tmp_path / "m.c3d")[2]) == 30


def test_trc_for_opensim_can_be_turned_y_up(processed, tmp_path):
    track = read_joints_csv(processed / "joints.csv")
    assert main(["export", str(processed / "joints.csv"), str(tmp_path / "up.trc"), "--y-up"]) == 0
    text = (tmp_path / "up.trc").read_text().splitlines()
    assert text[0].startswith("PathFileType\t4\t(X/Y/Z)") and text[1].split("\t")[:5] == [
        "DataRate", "CameraRate", "NumFrames", "NumMarkers", "Units"]
    assert text[3].startswith("Frame#\tTime\tLSHO") and text[4].startswith("\t\tX1\tY1\tZ1")
    trc = read_with_trc_library(tmp_path / "up.trc")
    lsho = np.array(trc["LSHO"], float)
    seen = np.isfinite(track.joints[:, 0]).all(-1)
    assert np.allclose(lsho[seen, 1], track.joints[seen, 0, 2], atol=1e-4)  # height is Y
    assert np.allclose(lsho[seen, 2], -track.joints[seen, 0, 1], atol=1e-4)
    assert trc["Time"][1] == pytest.approx(1 / 30, abs=1e-6)


def bvh_forward_kinematics(path):
    """Joint positions (F, 3) per joint from a BVH parsed by the `bvh` package, computed here."""
    from bvh import Bvh
    from scipy.spatial.transform import Rotation

    with open(path) as handle:
        parsed = Bvh(handle.read())
    names = parsed.get_joints_names()
    rotations, positions = {}, {}
    for name in names:
        channels = parsed.joint_channels(name)
        values = np.array(parsed.frames_joint_channels(name, channels), float)
        rotation_channels = [c for c in channels if c.endswith("rotation")]
        order = "".join(c[0] for c in rotation_channels)
        angles = values[:, [channels.index(c) for c in rotation_channels]]
        local = Rotation.from_euler(order.upper(), angles, degrees=True).as_matrix()
        offset = np.array(parsed.joint_offset(name), float)
        parent = parsed.joint_parent(name)
        if parent is None:
            moved = values[:, [channels.index(c) for c in ("Xposition", "Yposition", "Zposition")]]
            positions[name], rotations[name] = moved + offset, local
        else:
            positions[name] = positions[parent.name] + rotations[parent.name] @ offset
            rotations[name] = rotations[parent.name] @ local
    return positions, parsed


def bvh_errors_mm(positions, joints_mm, scale_to_mm):
    y_up_to_z_up = np.array([[1.0, 0, 0], [0, 0, -1], [0, 1, 0]])
    errors = []
    for j, joint in enumerate(JOINTS):
        found = positions[BVH_JOINT_OF[joint]] @ y_up_to_z_up.T * scale_to_mm
        seen = np.isfinite(joints_mm[:, j]).all(-1)
        errors.append(np.linalg.norm(found[seen] - joints_mm[seen, j], axis=-1))
    return np.concatenate(errors)


def test_bvh_of_a_take_reproduces_the_joints(processed, tmp_path, report):
    assert main(["export", str(processed / "joints.csv"), str(tmp_path / "take.bvh"), "--bvh-unit", "cm"]) == 0
    positions, parsed = bvh_forward_kinematics(tmp_path / "take.bvh")
    track = read_joints_csv(processed / "joints.csv")
    assert parsed.nframes == len(track.frames) and parsed.frame_time == pytest.approx(1 / 30, abs=1e-6)
    assert {"Hips", "Spine", "Neck", "Head", "LeftArm", "RightUpLeg"} <= set(parsed.get_joints_names())
    errors = bvh_errors_mm(positions, track.joints, 10.0)
    assert np.median(errors) <= 10.0
    report(f"BVH of the demo take: median {np.median(errors):.1f} mm, 95 % {np.percentile(errors, 95):.1f} mm")


@pytest.mark.parametrize("take", [p for p in REAL_TAKES if p.stem != "meshpose"], ids=lambda p: p.stem)
def test_bvh_of_every_real_take_reproduces_its_joints(take, tmp_path, capsys):
    from chromocap.core.csm import joints_from_markers

    assert main(["export", str(take), str(tmp_path / "t.bvh")]) == 0
    capsys.readouterr()
    positions, _ = bvh_forward_kinematics(tmp_path / "t.bvh")
    errors = bvh_errors_mm(positions, joints_from_markers(read_csm(take)), 1000.0)
    assert np.median(errors) <= 10.0


@pytest.mark.skipif(shutil.which("blender") is None, reason="Blender is not installed (apt-get install blender)")
def test_blender_opens_the_bvh_upright_and_life_size(processed, tmp_path):
    bvh = tmp_path / "take.bvh"
    assert main(["export", str(processed / "joints.csv"), str(bvh)]) == 0
    out = tmp_path / "blender.json"
    run = subprocess.run(["blender", "-b", "--factory-startup", "--python", str(BLENDER_SCRIPT), "--", str(bvh),
                          str(out)], capture_output=True, text=True, timeout=300)
    assert out.exists(), run.stdout[-2000:] + run.stderr[-2000:]
    result = json.loads(out.read_text())
    track = read_joints_csv(processed / "joints.csv")
    assert len(result["frames"]) == len(track.frames)
    errors = []
    for f, frame in enumerate(result["frames"]):
        assert frame["Head"][2] > frame["Hips"][2] > frame["LeftFoot"][2]  # upright, Z up in Blender
        for j, joint in enumerate(JOINTS):
            if np.isfinite(track.joints[f, j]).all():
                errors.append(np.linalg.norm(np.array(frame[BVH_JOINT_OF[joint]]) * 1000 - track.joints[f, j]))
    assert np.median(errors) <= 10.0  # Blender metres = Chromocap's world in millimetres / 1000
    height = result["frames"][0]["Head"][2] - min(result["frames"][0]["LeftFoot"][2],
                                                  result["frames"][0]["RightFoot"][2])
    assert 1.2 < height < 2.2


@pytest.mark.parametrize(("name", "content", "words"), [
    ("cut.c3d", None, "cut short"),
    ("no-order.csm", "$Filename x\n$FirstFrame 1\n$LastFrame 1\n$Rate 30\n$Points\n1 1 2 3\n", "no $Order"),
    ("columns.trc", None, "line 7: 8 columns, 11 expected"),
])
def test_bad_files_get_one_line_and_nothing_is_written(processed, tmp_path, capsys, name, content, words):
    source = tmp_path / name
    if name == "cut.c3d":
        assert main(["export", str(processed / "joints.csv"), str(tmp_path / "whole.c3d")]) == 0
        source.write_bytes((tmp_path / "whole.c3d").read_bytes()[:3000])
    elif name == "columns.trc":
        assert main(["export", str(processed / "joints.csv"), str(tmp_path / "whole.trc"), "--markers", "joints"]) == 0
        lines = (tmp_path / "whole.trc").read_text().splitlines()
        header = lines[:3] + ["Frame#\tTime\tLSHO\t\t\tLELB\t\t\tLWRI", "\t\tX1\tY1\tZ1\tX2\tY2\tZ2\tX3\tY3\tZ3", ""]
        header[2] = header[2].replace("\t12\t", "\t3\t", 1)
        source.write_text("\n".join(header + ["1\t0\t1\t2\t3\t4\t5\t6"]) + "\n")
    else:
        source.write_text(content)
    capsys.readouterr()
    target = tmp_path / "out.csm"
    assert main(["export", str(source), str(target)]) == 2
    err = capsys.readouterr().err
    assert words in err and name in err and len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert not target.exists()


def test_export_refuses_unknown_formats_and_overwriting_its_input(processed, tmp_path, capsys):
    assert main(["export", str(processed / "joints.csv"), str(tmp_path / "x.fbx")]) == 2
    assert "unknown export format '.fbx'" in capsys.readouterr().err
    copy = tmp_path / "j.csv"
    shutil.copy(processed / "joints.csv", copy)
    assert main(["export", str(copy), str(copy)]) == 2
    assert "would overwrite the input" in capsys.readouterr().err


def test_dropouts_survive_c3d_and_trc(processed, tmp_path, capsys):
    original = read_csm(processed / "capture.csm")
    dropped = ~np.isfinite(original.points).all(-1)
    assert dropped.any()  # the demo take has a few joints no camera pair saw
    for there in ("t.c3d", "t.trc"):
        assert main(["export", str(processed / "capture.csm"), str(tmp_path / there)]) == 0
        assert main(["export", str(tmp_path / there), str(tmp_path / f"{there}.csm")]) == 0
        again = read_csm(tmp_path / f"{there}.csm")
        assert np.array_equal(~np.isfinite(again.points).all(-1), dropped)
        assert np.nanmax(np.abs(again.points - original.points)) <= CSM_PRECISION_MM
    assert "DROPOUT" in (tmp_path / "t.trc.csm").read_text()
    capsys.readouterr()
