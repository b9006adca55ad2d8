"""Fixed-point rows: the text every exchange format writes its numbers in."""

from __future__ import annotations

import numpy as np
import pytest

from chromocap.core.numbers import format_rows


def test_rows_match_formatting_each_value():
    values = np.array([[1.23456, -0.0004, 1e6], [np.nan, 2.5, -np.inf]])
    assert format_rows(values, 3, ",") == ["1.235,-0.000,1000000.000", ",2.500,"]
    assert format_rows(values, 1, "\t", missing="NA") == ["1.2\t-0.0\t1000000.0", "NA\t2.5\tNA"]


def test_a_group_with_a_missing_value_is_missing_whole():
    values = np.array([[1.0, 2.0, 3.0, 4.0, np.nan, 6.0], [np.nan] * 6])
    rows = format_rows(values, 3, " ", missing="DROPOUT", group=3, group_separator="  ")
    assert rows == ["1.000 2.000 3.000  DROPOUT", "DROPOUT  DROPOUT"]
    assert np.isnan(values[0, 4]) and values[0, 3] == 4.0  # the caller's array is left alone


def test_columns_must_fill_whole_groups():
    with pytest.raises(ValueError):
        format_rows(np.zeros((2, 4)), 3, " ", group=3, group_separator="  ")


def test_no_rows_make_no_lines():
    assert format_rows(np.zeros((0, 6)), 3, "\t", group=3, group_separator="\t") == []
    assert format_rows(np.zeros((0, 2)), 3, ",") == []


def test_each_row_alone_matches_the_whole_table():
    """The table is formatted in one call: every row still reads as it would on its own."""
    rng = np.random.default_rng(5)
    values = rng.normal(0, 500, (40, 6))
    values[rng.random(values.shape) < 0.15] = np.nan
    whole = format_rows(values, 2, " ", missing="DROPOUT", group=3, group_separator="\t")
    assert whole == [format_rows(row[None], 2, " ", missing="DROPOUT", group=3, group_separator="\t")[0]
                     for row in values]
