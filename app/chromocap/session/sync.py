"""`chromocap sync`: the camera offsets of independently started recordings, from the footage."""

from __future__ import annotations

import threading
from collections.abc import Callable

import numpy as np

from chromocap.core.sync import SyncEstimate, estimate_shifts
from chromocap.session.processing import open_session, process_session
from chromocap.session.session import Session

SEARCH_SECONDS = 10.0
"""How far apart the recordings may have started, either way."""


def estimate_offsets(session: Session, progress: Callable[[int, int], None] | None = None,
                     stop: threading.Event | None = None) -> tuple[tuple[int, ...], SyncEstimate]:
    """The offsets that line the session's cameras up, and how sure each is.

    Every camera's balls are named on its own (the thesis' rule, which needs no
    other camera: the actor should stand at some point), at offsets 0; camera
    1 keeps its offset and every other camera's follows from its best shift.
    Setting `stop` cancels (raises Cancelled).
    """
    unsynced = session.with_offsets([0] * len(session.cameras))
    opened = open_session(unsynced)
    result = process_session(opened, progress=progress, stop=stop, labelling="paper")
    pixels = np.stack([track.points for track in result.cameras])
    search = int(min(SEARCH_SECONDS * session.fps, pixels.shape[1] - 30))
    estimate = estimate_shifts(opened.cameras, pixels, max(search, 1))
    first = session.offsets[0]
    return tuple(int(first + s) for s in estimate.shifts), estimate


def estimate_lines(session: Session, offsets: tuple[int, ...], estimate: SyncEstimate) -> list[str]:
    """One line per camera: its new offset, the old one, the sub-frame remainder, error and confidence."""
    lines = []
    for c, entry in enumerate(session.cameras):
        if c == 0:
            lines.append(f"{entry.name}: offset {offsets[c]} (the reference)")
            continue
        lines.append(f"{entry.name}: offset {offsets[c]} (was {entry.offset}), {estimate.fraction[c]:+.2f} frame "
                     f"left over, error {estimate.errors_px[c]:.2f} px, confidence {estimate.confidence[c]:.2f}"
                     + ("" if estimate.sure[c] else " (low)"))
    return lines


def unsure_cameras(session: Session, estimate: SyncEstimate) -> list[str]:
    """Names of the cameras whose offset cannot be trusted."""
    return [e.name for e, ok in zip(session.cameras, estimate.sure, strict=True) if not ok]
