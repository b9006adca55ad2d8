"""Joint and colour names, in the fixed orders used everywhere (SPEC section 2)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

JOINTS: tuple[str, ...] = (
    "LSHO", "LELB", "LWRI", "RSHO", "RELB", "RWRI",
    "LHIP", "LKNE", "LANK", "RHIP", "RKNE", "RANK",
)
"""The twelve ball-carrying joints, thesis letters A..L."""

JOINT_INDEX: dict[str, int] = {name: i for i, name in enumerate(JOINTS)}

COLOURS: tuple[str, ...] = ("red", "yellow", "green", "cyan", "blue", "magenta")
"""Colour classes; class id in a label image is index + 1 (0 = no colour)."""

COLOUR_ALIASES: dict[str, str] = {"purple": "magenta"}

COLOUR_BGR: dict[str, tuple[int, int, int]] = {
    "red": (40, 40, 230),
    "yellow": (40, 220, 230),
    "green": (60, 210, 40),
    "cyan": (230, 220, 40),
    "blue": (230, 60, 40),
    "magenta": (220, 50, 220),
}
"""Saturated display colour of each class, BGR (also the demo's fabric colours)."""

SEGMENT_LENGTHS_MM: dict[tuple[str, str], float] = {
    ("LSHO", "RSHO"): 340.0, ("LHIP", "RHIP"): 250.0,
    ("LSHO", "LELB"): 290.0, ("LELB", "LWRI"): 260.0, ("RSHO", "RELB"): 290.0, ("RELB", "RWRI"): 260.0,
    ("LSHO", "LHIP"): 500.0, ("RSHO", "RHIP"): 500.0,
    ("LHIP", "LKNE"): 430.0, ("LKNE", "LANK"): 420.0, ("RHIP", "RKNE"): 430.0, ("RKNE", "RANK"): 420.0,
}
"""The twelve segments between ball-carrying joints, with a typical adult's length
(only their proportions matter much). A body keeps every one of them rigid,
give or take the skin the balls sit on."""

BONES: tuple[tuple[str, str], ...] = tuple(SEGMENT_LENGTHS_MM)
"""The segments by joint name: drawn in skeleton views, checked for length jumps."""

BONE_INDEX: np.ndarray = np.array([(JOINT_INDEX[a], JOINT_INDEX[b]) for a, b in BONES])
"""(12, 2) joint indices of each segment's ends, in `BONES` order."""

BONE_LENGTHS_MM: np.ndarray = np.array(list(SEGMENT_LENGTHS_MM.values()))
"""(12,) typical length of each segment, in `BONES` order."""


def _reach_mm() -> np.ndarray:
    """(12, 12) the shortest path between every two joints along the segments, of typical lengths."""
    reach = np.full((len(JOINTS), len(JOINTS)), np.inf)
    np.fill_diagonal(reach, 0.0)
    reach[BONE_INDEX[:, 0], BONE_INDEX[:, 1]] = reach[BONE_INDEX[:, 1], BONE_INDEX[:, 0]] = BONE_LENGTHS_MM
    for via in range(len(JOINTS)):  # Floyd-Warshall
        reach = np.minimum(reach, reach[:, via, None] + reach[None, via, :])
    return reach


REACH_MM: np.ndarray = _reach_mm()
"""(12, 12) how far apart two joints can be in a typical adult, whatever the pose: the segments between them
stretched in one line (a body keeps each rigid)."""


def joint_colours(colour_joints: Mapping[int, Sequence[int]]) -> np.ndarray:
    """(12,) int colour class id of each joint, from colour id -> the joints wearing it (0 where none)."""
    out = np.zeros(len(JOINTS), int)
    for colour, joints in colour_joints.items():
        out[list(joints)] = colour
    return out


def joint_distances(points: np.ndarray, pairs: np.ndarray) -> np.ndarray:
    """(..., P) distances in millimetres between the joints of each pair (P, 2) of joint indices in poses
    (..., 12, 3) millimetres; NaN where a joint is unknown."""
    offsets = points[..., pairs[:, 0], :] - points[..., pairs[:, 1], :]
    return np.sqrt((offsets * offsets).sum(axis=-1))


def segment_lengths(points: np.ndarray, segments: np.ndarray | None = None) -> np.ndarray:
    """(..., S) lengths in millimetres of `segments` (indices into `BONE_INDEX`, all twelve by default)
    in poses (..., 12, 3) millimetres; NaN where an end is unknown."""
    return joint_distances(points, BONE_INDEX if segments is None else BONE_INDEX[segments])


UPRIGHT_HEIGHT_RANK: dict[str, int] = {
    "SHO": 6, "ELB": 5, "HIP": 4, "WRI": 3, "KNE": 2, "ANK": 1,
}
"""How high each joint stands in an upright pose with the arms hanging.

The thesis names the higher of two same-coloured blobs as the upper-body
joint; this ranking generalises that rule to any pairing in `[markers]`.
"""


UPRIGHT_HEIGHT_MM: dict[str, float] = {
    "SHO": 1450.0, "ELB": 1150.0, "HIP": 950.0, "WRI": 850.0, "KNE": 500.0, "ANK": 100.0,
}
"""About how high above the floor each joint is when a typical adult stands with the arms hanging
(the same order as `UPRIGHT_HEIGHT_RANK`)."""


def upright_height_mm(joint: str) -> float:
    """Typical height of a joint above the floor in an upright pose, millimetres."""
    return UPRIGHT_HEIGHT_MM[joint[1:]]


def upright_rank(joint: str) -> int:
    """Height rank of a joint in an upright pose (larger is higher)."""
    return UPRIGHT_HEIGHT_RANK[joint[1:]]


def colour_name(name: str) -> str:
    """The canonical colour name for `name` (case-insensitive, aliases resolved).

    Raises ValueError for a name that is not one of the six classes.
    """
    key = COLOUR_ALIASES.get(name.strip().lower(), name.strip().lower())
    if key not in COLOURS:
        raise ValueError(f"unknown colour {name!r} (use one of {', '.join(COLOURS)})")
    return key
