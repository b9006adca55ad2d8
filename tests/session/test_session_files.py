"""session.toml and calibration.toml: round trips and one clear error per problem."""

from __future__ import annotations

import tomllib

import numpy as np
import pytest

from chromocap.core.camera import ring_layout
from chromocap.errors import CalibrationError, SessionError
from chromocap.session.calibration import calibration_toml, load_calibration, save_calibration
from chromocap.session.session import CameraEntry, Session, default_markers, load_session

LENS = np.array([-0.12, 0.02, 0.001, -0.001, 0.0])


def make_session(folder, cameras=3) -> Session:
    cams = ring_layout(560, count=cameras, distortion=LENS)
    save_calibration(folder / "calibration.toml", cams)
    entries = tuple(CameraEntry(c.name, f"{c.name}.avi", o) for c, o in zip(cams, (0, 5, -2, 1), strict=False))
    session = Session(folder, "t", 30.0, "calibration.toml", entries, default_markers())
    session.save()
    return session


def test_session_round_trip(tmp_path):
    session = make_session(tmp_path)
    back = load_session(tmp_path)
    assert back == session
    assert back.offsets == (0, 5, -2)
    assert load_session(tmp_path / "session.toml") == session


def test_save_with_backup_keeps_the_previous_file(tmp_path):
    session = make_session(tmp_path)
    before = session.path.read_text()
    backup = session.with_offsets([1, 2, 3]).save(backup=True)
    assert backup is not None and backup.read_text() == before
    assert load_session(tmp_path).offsets == (1, 2, 3)


def test_calibration_uses_aniposelib_layout(tmp_path):
    cams = ring_layout(700, count=3, distortion=LENS)
    data = tomllib.loads(calibration_toml(cams))
    assert list(data) == ["cam_0", "cam_1", "cam_2", "metadata"]
    table = data["cam_1"]
    assert set(table) == {"name", "size", "matrix", "distortions", "rotation", "translation"}
    assert table["size"] == [640, 480]
    assert np.allclose(table["translation"], cams[1].translation)
    save_calibration(tmp_path / "calibration.toml", cams)
    back = load_calibration(tmp_path / "calibration.toml")
    for a, b in zip(cams, back, strict=True):
        assert a.name == b.name and a.size == b.size
        for field in ("matrix", "distortion", "rotation", "translation"):
            assert np.allclose(getattr(a, field), getattr(b, field))


def test_camera_order_is_kept_as_written(tmp_path):
    cams = ring_layout(700, count=12)
    save_calibration(tmp_path / "calibration.toml", cams)
    assert [c.name for c in load_calibration(tmp_path / "calibration.toml")] == [f"cam{i}" for i in range(1, 13)]


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda t: t.replace("[markers]", "[markers\n"), "malformed TOML"),
        (lambda t: t.replace('LANK = "green"\n', ""), "lacks joint LANK"),
        (lambda t: t.replace('LANK = "green"', 'LANK = "orange"'), "unknown colour"),
        (lambda t: t.replace("fps = 30.0", 'fps = "fast"'), "fps"),
        (lambda t: t.replace('name = "cam2"', 'name = "cam9"'), "'cam9' is not in calibration.toml"),
        (lambda t: t.replace("offset = 5", "offset = 5.5"), "offset"),
        (lambda t: t.replace("offset = 5", "ofset = 5"),
         r"unknown key 'ofset' in \[\[cameras\]\] #2 \(did you mean 'offset'\?\)"),
        (lambda t: t.replace("min_area", "min_aera"),
         r"unknown key 'min_aera' in \[detection\] \(did you mean 'min_area'\?\)"),
        (lambda t: t.replace("[session]", "[sesion]"),
         r"unknown key 'sesion' in the top level \(did you mean 'session'\?\)"),
        (lambda t: t + "\n[calibration.wand]\nlenght_mm = 500\n",
         r"unknown key 'lenght_mm' in \[calibration.wand\]"),
        (lambda t: t.replace('LANK = "green"', 'LANKLE = "green"'),
         r"unknown joint 'LANKLE' \(did you mean 'LANK'\?\)"),
        (lambda t: t.replace('LANK = "green"', 'LANK = "green"\nlank = "green"'), "names joint LANK twice"),
        (lambda t: t.replace('LANK = "green"', 'LANK = "red"'), r"puts 3 joints on red \(LSHO LHIP LANK\)"),
    ],
)
def test_bad_session_files_name_the_file_and_the_problem(tmp_path, edit, message):
    session = make_session(tmp_path)
    session.path.write_text(edit(session.path.read_text()))
    with pytest.raises(SessionError, match=message) as caught:
        load_session(tmp_path).load_cameras()
    assert "session.toml" in str(caught.value)


def test_purple_is_magenta(tmp_path):
    session = make_session(tmp_path)
    text = session.path.read_text().replace('RWRI = "magenta"', 'RWRI = "Purple"')
    session.path.write_text(text)
    assert load_session(tmp_path).markers["RWRI"] == "magenta"


def test_missing_session_is_a_clear_error(tmp_path):
    with pytest.raises(SessionError, match="session.toml not found"):
        load_session(tmp_path / "nowhere")


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("[cam_0]\nname = 'a'\n", "has no 'size'"),
        ("[cam_0\n", "malformed TOML"),
        ("[metadata]\nerror = 0\n", "no camera tables"),
        ("[cam_0]\nname='a'\nsize=[640,480]\nmatrix=[[1,0,0],[0,1,0]]\n", "matrix has shape"),
    ],
)
def test_bad_calibration_names_the_problem(tmp_path, text, message):
    path = tmp_path / "calibration.toml"
    path.write_text(text)
    with pytest.raises(CalibrationError, match=message):
        load_calibration(path)


def test_calibration_tables_survive_a_save(tmp_path):
    session = make_session(tmp_path)
    text = session.path.read_text() + '\n[calibration.wand]\ncolours = ["red", "blue"]\nlength_mm = 500.0\n'
    session.path.write_text(text)
    loaded = load_session(tmp_path)
    assert loaded.rig_calibration == {"wand": {"colours": ["red", "blue"], "length_mm": 500.0}}
    loaded.with_offsets([1, 1, 1]).save()
    again = load_session(tmp_path)
    assert again.rig_calibration == loaded.rig_calibration and again.offsets == (1, 1, 1)


@pytest.mark.parametrize("value", ['"fifty"', "-50", "0", "true"])
def test_a_ball_diameter_that_is_no_length_is_named(tmp_path, value):
    session = make_session(tmp_path)
    session.path.write_text(session.path.read_text() + f"\n[calibration.balls]\ndiameter_mm = {value}\n")
    with pytest.raises(SessionError, match=r"\[calibration.balls\] diameter_mm must be a length"):
        load_session(tmp_path)


def test_the_ball_diameter_defaults_to_50_mm(tmp_path):
    session = make_session(tmp_path)
    assert load_session(tmp_path).ball_diameter_mm == 50.0
    session.path.write_text(session.path.read_text() + "\n[calibration.balls]\ndiameter_mm = 38\n")
    assert load_session(tmp_path).ball_diameter_mm == 38.0


def test_a_wrist_on_the_colour_of_its_elbow_is_warned_of(tmp_path):
    """A limb's last joint on the colour of the joint before it cannot always be named (a folded arm
    keeps both segments' lengths either way round): the session says so; the usual pairings do not."""
    from dataclasses import replace

    session = make_session(tmp_path)
    assert session.marker_warnings() == ()
    markers = dict(session.markers)  # each colour on an arm joint and the leg joint below it
    markers["RWRI"], markers["RKNE"] = markers["RKNE"], markers["RWRI"]  # elbow with wrist, knee with ankle
    warned = replace(session, markers=markers).marker_warnings()
    assert len(warned) == 1 and "folded" in warned[0]
    assert "RELB and RWRI" in warned[0] and "RKNE and RANK" in warned[0] and "LWRI" not in warned[0]
