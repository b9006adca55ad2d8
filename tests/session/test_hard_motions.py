"""Joint identity beyond upright poses (issue 4): real motions, including a fall.

On renders of the real sit-to-stand and hop-on-one-leg takes and of a walk
tipped over until the actor lies on the floor: >= 99.5 % of detections
labelled right, no identity swap longer than one frame, >= 99 % of joint-frames
visible in >= 2 cameras triangulated, RMS <= 6 mm. The thesis rule
(`labelling="paper"`) is kept for comparison and fails the fall.
"""

from __future__ import annotations

import numpy as np
import pytest

from chromocap.core.csm import read_csm
from chromocap.core.skeleton import COLOURS, JOINTS
from chromocap.core.synth import drop_reference_pose, place_in_volume, tip_over
from chromocap.paths import demo_motion_path
from chromocap.session.demo import DemoSpec, GroundTruth, write_demo_session
from chromocap.session.processing import open_session, process_session
from tests.conftest import csm_sample
from tests.evaluation import Score, score


def fall_motion():
    walk = place_in_volume(drop_reference_pose(read_csm(csm_sample("walk2falldown.csm"))))
    return tip_over(walk, start=20, duration=25, axis_deg=90)


MOTIONS = {
    "sit to stand": lambda: DemoSpec(frames=150, motion=read_csm(demo_motion_path("sit2stand")), seed=11),
    "hop on one leg": lambda: DemoSpec(frames=64, motion=read_csm(csm_sample("hoponeleg.csm")), seed=12),
    "fall and lie": lambda: DemoSpec(frames=110, motion=fall_motion(), seed=13),
}


@pytest.fixture(scope="module", params=sorted(MOTIONS))
def hard_session(request, tmp_path_factory):
    spec = MOTIONS[request.param]()
    return request.param, write_demo_session(tmp_path_factory.mktemp("hard"), spec)


def evaluate(session, labelling: str) -> Score:
    result = process_session(open_session(session), labelling=labelling)
    colours = np.array([COLOURS.index(session.markers[j]) + 1 for j in JOINTS])
    return score(result, GroundTruth.load(session.folder), colours)


def test_tracking_keeps_identity_through_hard_motions(hard_session, capsys):
    name, session = hard_session
    result = evaluate(session, "tracking")
    with capsys.disabled():
        print(f"\n  {name}: {result.summary()}")
    assert result.label_accuracy >= 0.995
    assert result.longest_swap <= 1
    assert result.completeness >= 0.99
    assert result.rms_mm <= 6.0


def test_thesis_rule_is_still_available_and_fails_lying_down(hard_session, capsys):
    name, session = hard_session
    result = evaluate(session, "paper")
    with capsys.disabled():
        print(f"\n  {name} (thesis rule): {result.summary()}")
    if name == "fall and lie":
        assert result.label_accuracy < 0.9 and result.longest_swap > 10
