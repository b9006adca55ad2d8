"""Naming the joints from the blobs of one camera frame (SPEC 1.3).

Each colour is worn by the joints that `[markers]` gives it, normally one arm
joint and one leg joint. With as many blobs of a colour as joints, the higher
blob in the image goes to the joint that stands higher in an upright pose
(the thesis rule, generalised to any pairing). With fewer blobs, each blob
goes to the joint whose last known position in this camera is nearest; a
blob that no history can place stays unlabelled.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from itertools import permutations

import numpy as np

from chromocap.core.blobs import Blobs
from chromocap.core.skeleton import JOINTS, upright_rank


def _nearest_assignment(
    candidates: np.ndarray, joints: Sequence[int], points: np.ndarray, last_known: np.ndarray,
) -> dict[int, int]:
    """Blob index per joint minimising the total distance to last known positions.

    Only joints with a last known position take part; returns joint -> blob.
    """
    known = [j for j in joints if np.all(np.isfinite(last_known[j]))]
    if not known:
        return {}
    best: tuple[float, dict[int, int]] = (np.inf, {})
    take = min(len(known), len(candidates))
    for chosen_joints in permutations(known, take):
        cost = 0.0
        for joint, blob in zip(chosen_joints, candidates[:take], strict=True):
            cost += float(np.linalg.norm(points[blob] - last_known[joint]))
        if cost < best[0]:
            best = (cost, dict(zip(chosen_joints, candidates[:take], strict=True)))
    return best[1]


def label_blobs(
    blobs: Blobs, colour_joints: Mapping[int, Sequence[int]], last_known: np.ndarray,
) -> np.ndarray:
    """Which blob is which joint in one camera frame.

    Parameters
    ----------
    blobs : the frame's blobs.
    colour_joints : colour class id -> indices of the joints wearing it.
    last_known : (12, 2) each joint's last labelled position in this camera,
        raw pixels, NaN where never seen.

    Returns
    -------
    (12,) int blob index per joint in `skeleton.JOINTS` order, -1 where unlabelled.
    """
    assignment = np.full(len(JOINTS), -1)
    for colour, joints in colour_joints.items():
        same = np.nonzero(blobs.colours == colour)[0]
        if len(same) == 0:
            continue
        # Extra blobs of a colour are most likely fragments or noise: keep the largest.
        candidates = same[np.argsort(-blobs.areas[same], kind="stable")][: len(joints)]
        if len(joints) == 1:
            assignment[joints[0]] = candidates[0]
            continue
        ranks = [upright_rank(JOINTS[j]) for j in joints]
        if len(candidates) == len(joints) and len(set(ranks)) == len(ranks):
            by_height = sorted(joints, key=lambda j: -upright_rank(JOINTS[j]))
            top_down = candidates[np.argsort(blobs.centres[candidates, 1], kind="stable")]
            for joint, blob in zip(by_height, top_down, strict=True):
                assignment[joint] = blob
            continue
        for joint, blob in _nearest_assignment(candidates, joints, blobs.centres, last_known).items():
            assignment[joint] = blob
    return assignment
