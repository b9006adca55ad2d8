"""nan_median: numpy's nanmedian, number for number."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from chromocap.core.medians import nan_median


@pytest.mark.parametrize("shape", [(1,), (7,), (8,), (3, 5), (4, 1, 6), (1201,)])
def test_equals_numpys_nanmedian_on_every_axis(rng, shape):
    values = rng.normal(100.0, 30.0, shape)
    values[rng.random(shape) < 0.3] = np.nan
    if len(shape) > 1:
        values[0] = np.nan  # a slice with no number at all
    for axis in [None, *range(len(shape))]:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # numpy's all-NaN warning
            expected = np.nanmedian(values, axis=axis)
        assert np.array_equal(nan_median(values, axis=axis), expected, equal_nan=True), axis


def test_one_number_is_a_float_and_nothing_is_nan():
    assert nan_median(np.array([3.0, np.nan, 1.0, 2.0])) == 2.0
    assert isinstance(nan_median(np.array([1.0, 2.0])), float)
    assert np.isnan(nan_median(np.array([np.nan, np.nan])))
    assert nan_median(np.empty((3, 0)), axis=1).shape == (3,)
