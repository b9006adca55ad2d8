"""Pieces of the tracker: merged and ambiguous views, the skeleton check, the capture volume."""

from __future__ import annotations

import numpy as np

from chromocap.core.blobs import Blobs
from chromocap.core.camera import ring_layout
from chromocap.core.skeleton import JOINT_INDEX
from chromocap.core.tracking import AMBIGUOUS, MERGED, _in_volume, _match_predictions, skeleton_misfit


def blobs_at(points, radii, areas):
    points = np.asarray(points, float)
    n = len(points)
    return Blobs(points, points, np.asarray(areas), np.ones(n, np.uint8), np.zeros((n, 4), np.int32),
                 np.asarray(radii, float))


def predictions(**where):
    out = np.full((12, 2), np.nan)
    for joint, xy in where.items():
        out[JOINT_INDEX[joint]] = xy
    return out


E, K = JOINT_INDEX["LELB"], JOINT_INDEX["LKNE"]


def test_clear_predictions_name_both_blobs():
    blobs = blobs_at([[100, 100], [120, 300]], [5, 5], [80, 80])
    matched, flag = _match_predictions(blobs, np.array([0, 1]), [E, K],
                                       predictions(LELB=[103, 98], LKNE=[118, 305]), 38.0)
    assert matched == {E: 0, K: 1} and flag == 0


def test_nearly_meeting_predictions_name_neither():
    blobs = blobs_at([[100, 100], [104, 100]], [4, 4], [50, 50])
    matched, flag = _match_predictions(blobs, np.array([0, 1]), [E, K],
                                       predictions(LELB=[102, 100], LKNE=[102.5, 100]), 38.0)
    assert matched == {} and flag == AMBIGUOUS


def test_two_balls_merged_into_one_blob_name_neither():
    blobs = blobs_at([[100, 100]], [9], [230])
    matched, flag = _match_predictions(blobs, np.array([0]), [E, K],
                                       predictions(LELB=[95, 100], LKNE=[105, 101]), 38.0)
    assert matched == {} and flag == MERGED


def test_skeleton_misfit_tells_a_swap():
    pose = np.array([
        [0, 170, 1450], [0, 250, 1170], [0, 260, 910], [0, -170, 1450], [0, -250, 1170], [0, -260, 910],
        [0, 125, 950], [0, 125, 520], [0, 125, 100], [0, -125, 950], [0, -125, 520], [0, -125, 100],
    ], float)
    swapped = pose.copy()
    swapped[[E, K]] = swapped[[K, E]]
    assert skeleton_misfit(pose) < 0.5
    assert skeleton_misfit(swapped) > skeleton_misfit(pose) + 1.0


def test_capture_volume():
    cams = ring_layout(560)
    points = np.array([[0, 0, 1000], [0, 0, -500], [5000, 0, 1000], [np.nan, 0, 0]])
    assert _in_volume(cams, points).tolist() == [True, False, False, False]
