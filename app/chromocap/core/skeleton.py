"""Joint and colour names, in the fixed orders used everywhere (SPEC section 2)."""

from __future__ import annotations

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

BONES: tuple[tuple[str, str], ...] = (
    ("LSHO", "RSHO"), ("LHIP", "RHIP"),
    ("LSHO", "LELB"), ("LELB", "LWRI"), ("RSHO", "RELB"), ("RELB", "RWRI"),
    ("LSHO", "LHIP"), ("RSHO", "RHIP"),
    ("LHIP", "LKNE"), ("LKNE", "LANK"), ("RHIP", "RKNE"), ("RKNE", "RANK"),
)
"""Segments drawn between joints in skeleton views."""

UPRIGHT_HEIGHT_RANK: dict[str, int] = {
    "SHO": 6, "ELB": 5, "HIP": 4, "WRI": 3, "KNE": 2, "ANK": 1,
}
"""How high each joint stands in an upright pose with the arms hanging.

The thesis names the higher of two same-coloured blobs as the upper-body
joint; this ranking generalises that rule to any pairing in `[markers]`.
"""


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
