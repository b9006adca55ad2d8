"""`chromocap calibrate` on rendered calibration footage of a rig with known cameras."""

from __future__ import annotations

import numpy as np
import pytest

from chromocap.cli import main
from chromocap.core.camera import Camera
from chromocap.core.wand import rotation_between_deg
from chromocap.session.calibration import load_calibration
from chromocap.session.demo import CalibrationFootageSpec, DemoSpec, write_calibration_footage, write_demo_session
from chromocap.session.session import load_session
from tests.rigs import tilted_rig


def rig() -> list[Camera]:
    """Three unevenly spaced, tilted and rolled cameras with distortion and off-centre principal points."""
    return tilted_rig(((15, 1700, 560, 2.0, (328, 231)), (140, 1300, 600, -2.0, (311, 247)),
                       (250, 2100, 540, 1.0, (318, 236))), 3200.0, (-0.18, 0.04, 0.001, -0.001, 0.0))


@pytest.fixture(scope="module")
def filmed(tmp_path_factory):
    """A session of the rig, with calibration footage and no calibration.toml."""
    truth = rig()
    folder = tmp_path_factory.mktemp("calibrate") / "session"
    session = write_demo_session(folder, DemoSpec(frames=45, cameras=truth, offsets=(0, 4, -2), seed=9))
    write_calibration_footage(load_session(folder), truth, CalibrationFootageSpec())
    (folder / "calibration.toml").rename(folder / "true-calibration.toml")
    return folder, truth, session


@pytest.fixture(scope="module")
def calibrated(filmed):
    """`chromocap calibrate` run on the filmed session: (folder, truth, printed lines)."""
    folder, truth, _ = filmed
    import contextlib
    import io

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(["calibrate", str(folder)])
    assert code == 0, err.getvalue()
    return folder, truth, out.getvalue()


def test_calibrate_from_nothing(calibrated, report):
    folder, truth, out = calibrated
    assert out.count("intrinsics cam") == 3 and out.count("extrinsics cam") == 3 and "wand length" in out
    assert "floor:" in out
    cams = load_calibration(folder / "calibration.toml")
    fx = [abs(c.matrix[0, 0] / t.matrix[0, 0] - 1) for c, t in zip(cams, truth, strict=True)]
    pp = [float(np.linalg.norm(c.matrix[:2, 2] - t.matrix[:2, 2])) for c, t in zip(cams, truth, strict=True)]
    rot = [rotation_between_deg(c.rotation, t.rotation) for c, t in zip(cams, truth, strict=True)]
    centre = [float(np.linalg.norm(c.position - t.position)) for c, t in zip(cams, truth, strict=True)]
    report(f"calibrate from nothing: fx off {max(fx):.2%}, principal point off {max(pp):.1f} px, "
           f"rotations off {max(rot):.2f} deg, centres off {max(centre):.1f} mm\n{out}")
    assert max(fx) < 0.01 and max(pp) < 4.0 and max(rot) < 0.5 and max(centre) < 25.0
    assert (folder / "calibration" / "report.txt").exists() and (folder / "calibration" / "report.png").exists()
    metadata = __import__("tomllib").loads((folder / "calibration.toml").read_text())["metadata"]
    assert metadata["made_by"] == "chromocap calibrate" and set(metadata["rms_px"]) == {"cam1", "cam2", "cam3"}
    # aniposelib reads the file with the `toml` package, every table but [metadata] a camera.
    import toml

    tables = toml.load(folder / "calibration.toml")
    cameras = [tables[k] for k in sorted(tables) if k != "metadata"]
    assert [c["name"] for c in cameras] == ["cam1", "cam2", "cam3"]
    for table in cameras:
        assert np.array(table["matrix"]).shape == (3, 3) and len(table["distortions"]) == 5
        assert len(table["rotation"]) == 3 and len(table["translation"]) == 3 and table["size"] == [640, 480]


def test_a_take_processed_with_the_calibration_is_as_accurate_as_with_the_truth(calibrated, report):
    from chromocap.core.skeleton import COLOURS, JOINTS
    from chromocap.session.demo import GroundTruth
    from chromocap.session.processing import open_session, process_session
    from tests.evaluation import score

    folder, _, _ = calibrated
    session = load_session(folder)
    truth = GroundTruth.load(folder)
    colours = np.array([COLOURS.index(session.markers[j]) + 1 for j in JOINTS])
    ours = score(process_session(open_session(session)), truth, colours)
    (folder / "calibration.toml").rename(folder / "ours.toml")
    (folder / "true-calibration.toml").rename(folder / "calibration.toml")
    try:
        exact = score(process_session(open_session(session)), truth, colours)
    finally:
        (folder / "calibration.toml").rename(folder / "true-calibration.toml")
        (folder / "ours.toml").rename(folder / "calibration.toml")
    report(f"take with our calibration: {ours.summary()}\ntake with the true one: {exact.summary()}")
    assert ours.rms_mm <= 1.5 * exact.rms_mm + 1.0
    assert ours.completeness >= exact.completeness - 0.01


def _copy_with_calibration(filmed, tmp_path):
    import shutil

    folder, _, _ = filmed
    copy = tmp_path / "copy"
    shutil.copytree(folder, copy, ignore=shutil.ignore_patterns("out", "truth"))
    shutil.copy(folder / "true-calibration.toml", copy / "calibration.toml")
    return copy


def _edit_session(copy, old, new):
    text = (copy / "session.toml").read_text()
    assert old in text
    (copy / "session.toml").write_text(text.replace(old, new))


BAD_FOOTAGE = {
    "a camera without wand footage": (
        ["--step", "extrinsics"], lambda d: (d / "calibration" / "cam2.wand.avi").unlink(),
        "no extrinsics footage for camera cam2"),
    "wand colours that are not in the footage": (
        ["--step", "extrinsics"],
        lambda d: _edit_session(d, 'colours = ["red", "blue"]', 'colours = ["green", "cyan"]'),
        "sees both wand balls (green and cyan) in only 0 frames"),
    "an L-frame ball of a colour not there": (
        ["--step", "floor"], lambda d: _edit_session(d, 'y_axis = "blue"', 'y_axis = "magenta"'),
        "the magenta L-frame ball is seen by no camera"),
    "a board never found": (
        ["--step", "intrinsics"], lambda d: _edit_session(d, '"DICT_4X4_50"', '"DICT_5X5_50"'),
        "is never found in camera cam1's footage"),
    "no footage at all": (
        [], lambda d: __import__("shutil").rmtree(d / "calibration"), "no calibration footage here"),
    "a misspelt calibration key": (
        [], lambda d: _edit_session(d, "length_mm = 500.0", "lenght_mm = 500.0"),
        "unknown key 'lenght_mm' in [calibration.wand] (did you mean 'length_mm'?)"),
}


@pytest.mark.parametrize("case", sorted(BAD_FOOTAGE))
def test_bad_footage_is_one_clear_line_and_changes_nothing(case, filmed, tmp_path, capsys):
    options, breakage, problem = BAD_FOOTAGE[case]
    copy = _copy_with_calibration(filmed, tmp_path)
    breakage(copy)
    before = (copy / "calibration.toml").read_text()
    code = main(["calibrate", str(copy), *options])
    out, err = capsys.readouterr()
    lines = [line for line in err.splitlines() if not line.startswith("calibrating")]
    assert code == 2 and len(lines) == 1, err
    assert problem in lines[0] and "Traceback" not in err
    assert (copy / "calibration.toml").read_text() == before
    assert not (copy / "calibration.toml.bak").exists()


def test_extrinsics_alone_keep_the_world_of_the_previous_calibration(filmed, tmp_path, capsys):
    copy = _copy_with_calibration(filmed, tmp_path)
    truth = load_calibration(copy / "calibration.toml")
    assert main(["calibrate", str(copy), "--step", "extrinsics"]) == 0
    capsys.readouterr()
    cams = load_calibration(copy / "calibration.toml")
    assert (copy / "calibration.toml.bak").exists()
    assert rotation_between_deg(cams[0].rotation, truth[0].rotation) < 1e-6
    assert np.linalg.norm(cams[0].position - truth[0].position) < 1e-6
    for ours, real in zip(cams[1:], truth[1:], strict=True):
        assert rotation_between_deg(ours.rotation, real.rotation) < 0.5
        assert np.linalg.norm(ours.position - real.position) < 25.0


def test_refine_a_bumped_rig_from_the_take(demo_session, tmp_path, capsys, report):
    import shutil

    from chromocap.core.refine import _similarity
    from chromocap.session.calibration import save_calibration
    from chromocap.session.demo import GroundTruth
    from chromocap.session.processing import open_session, process_session
    from tests.core.test_refine import bumped

    copy = tmp_path / "bumped"
    shutil.copytree(demo_session.folder, copy)
    truth = GroundTruth.load(copy)

    def aligned_rms() -> float:
        joints = process_session(open_session(load_session(copy))).track.joints.reshape(-1, 3)
        balls = truth.balls.reshape(-1, 3)
        ok = np.all(np.isfinite(joints), axis=1)
        scale, rotation, shift = _similarity(joints[ok], balls[ok])
        moved = scale * joints[ok] @ rotation.T + shift
        return float(np.sqrt(np.mean(np.sum((moved - balls[ok]) ** 2, axis=1))))

    exact = aligned_rms()
    save_calibration(copy / "calibration.toml",
                     bumped(load_calibration(copy / "calibration.toml"), np.random.default_rng(3)))
    before = aligned_rms()
    code = main(["calibrate", "refine", str(copy)])
    out, err = capsys.readouterr()
    assert code == 0, err
    after = aligned_rms()
    report(f"calibrate refine: take RMS {before:.1f} mm bumped, {after:.2f} mm refined, {exact:.2f} mm true\n"
           f"{out.strip()}")
    assert out.count("refine cam") == 3 and (copy / "calibration.toml.bak").exists()
    assert after <= 1.5 * exact + 1.0 and before > 3 * after
    metadata = __import__("tomllib").loads((copy / "calibration.toml").read_text())["metadata"]
    assert metadata["made_by"] == "chromocap calibrate refine"


def test_calibrate_refine_needs_one_session(tmp_path, capsys):
    code = main(["calibrate", "refine"])
    _, err = capsys.readouterr()
    assert code == 2 and "chromocap calibrate refine SESSION" in err


def test_a_dim_camera_sees_the_wand_with_gates_of_its_own(filmed, tmp_path, monkeypatch, report):
    """cam2's wand footage filmed at 0.4 of the exposure: at the session's gates the wand's balls shrink to their
    brightest cores (and are lost where small), so their centres move; with the camera's own gates each is found
    where the well exposed footage finds it, and the report says so."""
    import shutil

    from chromocap.core import colour
    from chromocap.session.calibrate import CalibrationReport, RigSettings, _observe, footage
    from chromocap.session.video import open_capture, write_video

    folder, truth, _ = filmed
    settings = RigSettings.from_session(load_session(folder))
    bright, _ = _observe(load_session(folder), truth, "extrinsics", settings.wand_colours, None, CalibrationReport())
    shutil.copytree(folder, tmp_path / "dim")
    session = load_session(tmp_path / "dim")
    path = footage(session, "cam2", "extrinsics")
    capture = open_capture(path)
    frames = []
    while (read := capture.read())[0]:
        frames.append((read[1] * 0.4).astype(np.uint8))
    capture.release()
    write_video(path, frames, session.fps)
    index = [c.name for c in truth].index("cam2")
    seen = np.isfinite(bright[index, ..., 0])

    def observed(share: float) -> tuple[float, float, list[str]]:
        """(share of cam2's wand views found, their median distance from the well exposed footage's, px)."""
        monkeypatch.setattr(colour, "DIM_SHARE", share)
        said = CalibrationReport()
        dim, _ = _observe(session, truth, "extrinsics", settings.wand_colours, None, said)
        found = seen & np.isfinite(dim[index, ..., 0])
        return found.sum() / seen.sum(), float(np.median(np.linalg.norm(dim[index] - bright[index], axis=-1)[found])), \
            said.lines

    own, kept = observed(colour.DIM_SHARE), observed(0.0)
    report(f"wand footage at 0.4 exposure: {100 * own[0]:.1f} % of the wand views found, {own[1]:.2f} px from the "
           f"well exposed footage's (own gates); {100 * kept[0]:.1f} %, {kept[1]:.2f} px (the session's)")
    assert len(own[2]) == 1 and own[2][0].startswith("extrinsics: camera 'cam2' shows its balls dim")
    assert not kept[2]
    assert own[0] >= 0.98 and own[1] < 0.5 * kept[1]
