"""The operator's label corrections: swap, reassign or clear a joint in one camera over frames."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from chromocap.core.skeleton import JOINTS

ACTIONS = ("swap", "reassign", "clear")
CORRECTED = 4
"""Flag bit: this label was set by a correction."""


@dataclass(frozen=True)
class LabelCorrection:
    """In camera `camera`, session frames `first`..`last` (inclusive):
    swap: joint and other trade labels; reassign: joint's blob becomes other's
    (other's own label is dropped); clear: joint is left unlabelled."""

    camera: str
    first: int
    last: int
    joint: str
    action: str
    other: str | None = None

    def __post_init__(self) -> None:
        if self.action not in ACTIONS:
            raise ValueError(f"correction action must be one of {', '.join(ACTIONS)}, not {self.action!r}")
        if self.joint not in JOINTS or (self.action != "clear" and self.other not in JOINTS):
            raise ValueError(f"correction names an unknown joint ({self.joint}, {self.other})")
        if self.action != "clear" and self.other == self.joint:
            raise ValueError("a correction needs two different joints")
        if self.last < self.first:
            raise ValueError("a correction's last frame comes before its first")

    def describe(self) -> str:
        frames = f"frame {self.first}" if self.first == self.last else f"frames {self.first}-{self.last}"
        what = {"swap": f"swap {self.joint} and {self.other}", "reassign": f"{self.joint} is really {self.other}",
                "clear": f"clear {self.joint}"}[self.action]
        return f"{self.camera}, {frames}: {what}"


def apply_corrections(
    assignment: np.ndarray, flags: np.ndarray, corrections: Sequence[LabelCorrection], camera_names: Sequence[str],
) -> None:
    """Apply corrections in order to (F, C, 12) blob assignments and flags, in place.

    Corrections naming a camera not in `camera_names` or frames outside the take are skipped.
    """
    frames = assignment.shape[0]
    for fix in corrections:
        if fix.camera not in camera_names:
            continue
        c = list(camera_names).index(fix.camera)
        span = slice(max(fix.first, 0), min(fix.last, frames - 1) + 1)
        j = JOINTS.index(fix.joint)
        if fix.action == "clear":
            assignment[span, c, j] = -1
            flags[span, c, j] |= CORRECTED
            continue
        k = JOINTS.index(fix.other)
        mine = assignment[span, c, j].copy()
        if fix.action == "swap":
            assignment[span, c, j] = assignment[span, c, k]
        else:
            assignment[span, c, j] = -1
        assignment[span, c, k] = mine
        flags[span, c, j] |= CORRECTED
        flags[span, c, k] |= CORRECTED
