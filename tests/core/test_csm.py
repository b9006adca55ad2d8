"""CSM: reading real files, writing readable ones, and the thirty derived markers."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from chromocap.core.csm import CSM_MARKERS, MarkerMotion, derive_markers, format_csm, parse_csm, read_csm
from chromocap.core.skeleton import JOINTS
from chromocap.errors import FormatError
from chromocap.paths import demo_motion_path
from tests.conftest import TESTS, csm_sample

# name: (first frame, last frame, rate) from the samples' README.
SAMPLES = {
    "meshpose.csm": (0, 2, 120.0),
    "sprint.csm": (43, 89, 30.0),
    "hoponeleg.csm": (83, 148, 30.0),
    "skip.csm": (60, 133, 30.0),
    "jog.csm": (73, 163, 30.0),
    "walk2falldown.csm": (86, 203, 30.0),
    "sit2stand.csm": (21, 273, 30.0),
}


@pytest.mark.parametrize("name", sorted(SAMPLES))
def test_reads_every_shared_sample_up_to_its_last_frame(name):
    motion = read_csm(csm_sample(name))
    first, last, rate = SAMPLES[name]
    assert motion.frames[0] == first and motion.frames[-1] == last
    assert np.array_equal(motion.frames, np.arange(first, last + 1))
    assert motion.rate == rate
    assert len(motion.markers) == 36 and motion.points.shape == (last - first + 1, 36, 3)
    assert np.all(np.isfinite(motion.points))
    head = np.mean([motion.marker(m)[:, 2] for m in ("LFHD", "RFHD", "LBHD", "RBHD")], axis=0)
    assert head.min() > 900 and head.max() < 1900  # millimetres, Z up


def test_columns_are_found_by_name_whatever_the_order():
    mesh = read_csm(csm_sample("meshpose.csm"))
    jog = read_csm(csm_sample("jog.csm"))
    assert mesh.markers != jog.markers
    for name in ("LFHD", "RANK", "LWRI"):
        assert np.allclose(mesh.marker(name)[0], jog.marker(name)[0])  # jog starts in the mesh pose


def test_known_values_and_irregularities():
    hop = read_csm(csm_sample("hoponeleg.csm"))
    frame = list(hop.frames).index(105)
    assert np.allclose(hop.marker("RKNE")[frame, 1:], [-1432.726, 441.742])
    assert np.allclose(hop.marker("LKNI")[frame, 1:], [-1432.726, 441.742])
    sit = read_csm(csm_sample("sit2stand.csm"))
    distance = np.linalg.norm(sit.marker("RWRE")[1:] - sit.marker("RWRI")[1:], axis=1)
    assert np.all((distance > 149) & (distance < 150.5))


def test_bundled_motion_is_readable():
    motion = read_csm(demo_motion_path())
    assert len(motion.frames) > 60


def test_write_then_read_keeps_values_and_dropouts(rng, tmp_path):
    points = rng.uniform(-2000, 2000, (5, len(CSM_MARKERS), 3))
    points[2, 7] = np.nan
    text = format_csm(CSM_MARKERS, points, 60.0, first_frame=10)
    assert "\r\n" in text and "DROPOUT" in text
    lines = text.split("\r\n")
    assert lines[lines.index("$Points") + 1].startswith("10  ")
    back = parse_csm(text)
    assert back.markers == CSM_MARKERS and back.rate == 60.0
    assert np.array_equal(back.frames, np.arange(10, 15))
    assert np.allclose(back.points, points, atol=5e-4, equal_nan=True)


def test_truncated_file_is_a_clear_error():
    text = format_csm(CSM_MARKERS, np.zeros((2, len(CSM_MARKERS), 3)), 30.0)
    with pytest.raises(FormatError, match="cut short"):
        parse_csm(text[: len(text) - 40].replace("$LastFrame 2", "$LastFrame 9"))
    with pytest.raises(FormatError, match=r"\$Order"):
        parse_csm("$Points\n1 2 3 4\n")


def thesis_sample() -> tuple[np.ndarray, MarkerMotion]:
    """The thesis' twelve joints (integers) and its sample CSM (SPEC 3)."""
    sample = read_csm(TESTS / "data" / "thesis_sample.csm")
    import csv

    with open(TESTS / "data" / "thesis_joints.csv") as handle:
        row = next(iter(csv.DictReader(handle)))
    joints = np.array([[float(row[f"{j}_{a}"]) for a in "xyz"] for j in JOINTS])[None]
    return joints, sample


def test_paper_derivation_reproduces_the_thesis_sample():
    joints, sample = thesis_sample()
    assert sample.markers == CSM_MARKERS
    assert np.abs(derive_markers(joints, "paper") - sample.points).max() < 1e-3


def upright_facing_x() -> np.ndarray:
    joints, _ = thesis_sample()
    joints = joints.copy()
    # Square the actor up: shoulders and hips level and parallel to Y, trunk vertical.
    for left, right in (("LSHO", "RSHO"), ("LHIP", "RHIP")):
        li, ri = JOINTS.index(left), JOINTS.index(right)
        joints[0, li, [0, 2]] = joints[0, ri, [0, 2]] = [-20, 360 if "SHO" in left else 230]
    return joints


def test_body_derivation_equals_paper_for_an_upright_actor_facing_x():
    joints = upright_facing_x()
    assert np.allclose(derive_markers(joints, "body"), derive_markers(joints, "paper"), atol=1e-9)


@pytest.mark.parametrize("turn_deg", [90, 180, -135])
def test_body_derivation_turns_with_the_actor(turn_deg):
    joints = upright_facing_x()
    t = np.deg2rad(turn_deg)
    rot = np.array([[np.cos(t), -np.sin(t), 0], [np.sin(t), np.cos(t), 0], [0, 0, 1]])
    turned = derive_markers(joints @ rot.T, "body")
    assert np.allclose(turned, derive_markers(joints, "body") @ rot.T, atol=1e-9)
    # The paper derivation does not: turned around, its head markers sink below the shoulders.
    paper = derive_markers(joints @ rot.T, "paper")
    if turn_deg == 180:
        head = CSM_MARKERS.index("LFHD")
        assert paper[0, head, 2] < joints[0, 0, 2]


def test_missing_joint_gives_missing_markers():
    joints = upright_facing_x()
    joints[0, JOINTS.index("LWRI")] = np.nan
    markers = derive_markers(joints, "body")
    missing = {CSM_MARKERS[i] for i in np.nonzero(np.isnan(markers[0, :, 0]))[0]}
    assert missing == {"LWRA", "LWRB", "LFIN"}


def test_unknown_derivation_is_refused():
    with pytest.raises(ValueError):
        derive_markers(np.zeros((1, 12, 3)), "sideways")


def test_reader_ignores_nul_padding(tmp_path: Path):
    text = format_csm(CSM_MARKERS, np.ones((3, len(CSM_MARKERS), 3)), 30.0)
    path = tmp_path / "padded.csm"
    path.write_bytes(text.encode() + b"\x00" * 500)
    assert len(read_csm(path).frames) == 3
