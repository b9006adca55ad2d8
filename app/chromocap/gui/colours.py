"""Display colours of the six ball colours, for Qt and pyqtgraph."""

from __future__ import annotations

import numpy as np

from chromocap.core.skeleton import COLOUR_BGR, COLOURS


def class_rgb(class_id: int) -> tuple[int, int, int]:
    """RGB of colour class 1..6 (grey for 0)."""
    if not 1 <= class_id <= len(COLOURS):
        return (160, 160, 160)
    b, g, r = COLOUR_BGR[COLOURS[class_id - 1]]
    return (r, g, b)


SEGMENTATION_LUT = np.array([(12, 12, 12)] + [class_rgb(k) for k in range(1, len(COLOURS) + 1)], np.uint8)
"""(7, 3) RGB of each class in the segmentation view (0 = near black)."""

SEGMENTATION_BGRA = np.concatenate([SEGMENTATION_LUT[:, ::-1], np.full((len(SEGMENTATION_LUT), 1), 255, np.uint8)],
                                   axis=1)
"""(7, 4) the same colours as BGRA, the layout `FrameImage` shows."""
