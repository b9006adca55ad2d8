"""Accuracy of the whole pipeline on synthetic footage with known ground truth.

Acceptance of issue 2: on upright motion, RMS 3D error <= 5 mm over joint-frames
visible in >= 2 cameras, >= 98 % of them triangulated, >= 99 % of detections
labelled right. Held on the demo and on rigs, lenses and colour assignments
the demo does not use.
"""

from __future__ import annotations

import numpy as np
import pytest

from chromocap.core.camera import Camera, ring_layout
from chromocap.core.skeleton import COLOURS, JOINTS
from chromocap.core.synth import RenderStyle
from chromocap.session.demo import DemoSpec, GroundTruth, write_demo_session
from chromocap.session.processing import open_session, process_session
from tests.evaluation import Score, score


def evaluate(session) -> Score:
    result = process_session(open_session(session))
    assert result.warnings == ()  # a well calibrated, synchronised take raises no doubt
    truth = GroundTruth.load(session.folder)
    colours = np.array([COLOURS.index(session.markers[j]) + 1 for j in JOINTS])
    return score(result, truth, colours)


def check(result: Score, report, label: str) -> None:
    report(f"{label}: {result.summary()}")
    assert result.rms_mm <= 5.0
    assert result.completeness >= 0.98
    assert result.label_accuracy >= 0.995
    assert result.recall >= 0.95


def test_demo_session_accuracy(demo_session, report):
    check(evaluate(demo_session), report, "demo")


SHUFFLED_MARKERS = {
    "LSHO": "blue", "RHIP": "blue", "RSHO": "yellow", "LHIP": "yellow",
    "LELB": "magenta", "RKNE": "magenta", "RELB": "red", "LANK": "red",
    "LWRI": "cyan", "RANK": "cyan", "RWRI": "green", "LKNE": "green",
}


def high_tilted_rig() -> list[Camera]:
    """Three cameras on a wider circle, 1.8 m up and looking down, with a stronger
    lens, rolled a little, not evenly spaced, with different focal lengths."""
    cams = []
    for i, (angle, focal, roll) in enumerate(((15, 600, 2.0), (140, 640, -3.0), (250, 580, 1.0))):
        a = np.deg2rad(angle)
        position = [3400 * np.cos(a), 3400 * np.sin(a), 1800]
        cams.append(Camera.looking_at(f"cam{i + 1}", position, [0, 0, 900], focal, (640, 480),
                                      np.array([-0.22, 0.06, -0.002, 0.001, 0.0]), roll_deg=roll))
    return cams


@pytest.fixture(scope="module")
def varied_session(tmp_path_factory):
    spec = DemoSpec(
        frames=75, cameras=high_tilted_rig(), offsets=(11, 0, -6), markers=SHUFFLED_MARKERS, seed=7,
        facing_deg=130.0, style=RenderStyle(light_direction=(-0.4, 0.3, 1.0), ambient=0.22, noise_sigma=3.0),
    )
    return write_demo_session(tmp_path_factory.mktemp("varied"), spec)


def test_other_rig_lens_and_colours(varied_session, report):
    check(evaluate(varied_session), report, "tilted rig, shuffled colours")


@pytest.fixture(scope="module")
def four_camera_session(tmp_path_factory):
    spec = DemoSpec(frames=60, cameras=ring_layout(520, count=4, radius_mm=2800, height_mm=1400,
                                                   aim_height_mm=900, first_angle_deg=45.0),
                    offsets=(0, -4, 3, 9), seed=3)
    return write_demo_session(tmp_path_factory.mktemp("four"), spec)


def test_four_cameras(four_camera_session, report):
    check(evaluate(four_camera_session), report, "four cameras")


MIXED_MARKERS = {
    "LSHO": "red", "RKNE": "red", "LELB": "yellow", "RHIP": "yellow", "LWRI": "green", "LKNE": "green",
    "RSHO": "cyan", "LANK": "cyan", "RELB": "blue", "RANK": "blue", "RWRI": "magenta", "LHIP": "magenta",
}
"""Each colour on one arm and one leg joint, but a jogger's wrist swings past the hip it shares a colour with."""


@pytest.fixture(scope="module")
def mixed_session(tmp_path_factory):
    return write_demo_session(tmp_path_factory.mktemp("mixed"), DemoSpec(frames=90, markers=MIXED_MARKERS, seed=31))


def test_colour_pairs_whose_heights_cross(mixed_session, report):
    tracked = evaluate(mixed_session)
    result = process_session(open_session(mixed_session), labelling="paper")
    colours = np.array([COLOURS.index(mixed_session.markers[j]) + 1 for j in JOINTS])
    paper = score(result, GroundTruth.load(mixed_session.folder), colours)
    report(f"crossing pairs, tracking: {tracked.summary()}\ncrossing pairs, thesis rule: {paper.summary()}")
    assert tracked.label_accuracy >= 0.995 and tracked.completeness >= 0.99
    assert paper.label_accuracy < 0.95  # the height rule cannot tell a raised wrist from a hip


TWIN_MARKERS = {
    "LSHO": "red", "RSHO": "red", "LELB": "yellow", "RELB": "yellow", "LWRI": "green", "RWRI": "green",
    "LHIP": "cyan", "RHIP": "cyan", "LKNE": "blue", "RKNE": "blue", "LANK": "magenta", "RANK": "magenta",
}
"""Each colour on a joint and its twin on the other side: outside the thesis' scheme, and where one camera
sees only one twin, the other twin's ball is easily given to the one that camera cannot see."""


@pytest.fixture(scope="module")
def twin_session(tmp_path_factory):
    return write_demo_session(tmp_path_factory.mktemp("twins"), DemoSpec(frames=120, markers=TWIN_MARKERS, seed=5))


def test_left_and_right_twins_of_one_colour(twin_session, report):
    """A followed joint given the blob of its hidden twin in one camera is caught by its other views, and the
    twin, which that blob shows, is found again (before: 96.6 % right, 87.9 % triangulated); a twin hidden behind
    the other is not given its blob by elimination (before: 99.2 % right)."""
    result = evaluate(twin_session)
    check(result, report, "left and right twins")
    assert result.completeness >= 0.99 and result.recall >= 0.99
