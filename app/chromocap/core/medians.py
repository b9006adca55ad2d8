"""Medians that ignore NaN, as numpy's, without numpy's first-use cost.

np.median and np.nanmedian load numpy.ma on their first call (30 ms of a
command's start, while the camera workers want the cores); a sort gives the
same numbers.
"""

from __future__ import annotations

import numpy as np


def nan_median(values: np.ndarray, axis: int | None = None) -> np.ndarray | float:
    """The median of `values` over `axis` (all of them with None), ignoring NaN, as np.nanmedian:
    the middle value, or the mean of the two middle values of an even count; NaN where none is a
    number (without np.nanmedian's warning). A float with axis None, else an array without that axis."""
    data = np.asarray(values, float)
    if axis is None:
        data, axis = data.ravel(), 0
    data = np.moveaxis(data, axis, -1)
    if data.shape[-1] == 0:
        middle = np.full(data.shape[:-1], np.nan)
    else:
        count = (~np.isnan(data)).sum(axis=-1)
        ordered = np.sort(data, axis=-1)  # NaN last: the numbers come first
        picks = np.stack([(count - 1) // 2, count // 2], axis=-1).clip(0, None)
        low, high = np.moveaxis(np.take_along_axis(ordered, picks, axis=-1), -1, 0)
        middle = (low + high) / 2
    return float(middle) if middle.ndim == 0 else middle
