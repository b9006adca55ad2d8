"""Fixed-point text for tables of numbers, one formatting call per row rather than per value.

The exchange formats (CSV, CSM, TRC) all write rows of millimetres or pixels
with a fixed number of decimals and a marker of their own for a missing value;
a long take has millions of them.
"""

from __future__ import annotations

import numpy as np


def format_rows(values: np.ndarray, decimals: int, separator: str, missing: str = "",
                group: int = 1, group_separator: str | None = None) -> list[str]:
    """Each row of `values` as text: fixed-point numbers joined by `separator`.

    values : (R, K) numbers; NaN and infinities are written as `missing`.
    With `group` > 1 the K values come in groups of that many (x y z of a
    marker): values within a group are joined by `separator`, groups by
    `group_separator`, and a group with any missing value is written as one
    `missing`. Returns R strings.
    """
    values = np.asarray(values, float)
    if values.ndim != 2:
        raise ValueError("values must be (rows, columns)")
    rows, columns = values.shape
    if columns % group:
        raise ValueError(f"{columns} columns do not come in groups of {group}")
    if rows == 0:
        return []
    values = np.where(np.isfinite(values), values, np.nan)
    if group > 1:
        grouped = values.reshape(rows, -1, group)
        grouped[np.isnan(grouped).any(axis=-1)] = np.nan
    number = f"%.{decimals}f"
    one_group = separator.join([number] * group)
    line = (separator if group_separator is None else group_separator).join([one_group] * (columns // group))
    nan_group = separator.join(["nan"] * group)
    # One formatting call for the whole table: a call per row costs as much again as the numbers.
    out = ((line + "\n") * rows % tuple(values.ravel().tolist())).split("\n")[:rows]
    between = separator if group == 1 else group_separator
    for r in np.nonzero(np.isnan(values).any(axis=1))[0].tolist():
        out[r] = _fill_missing(out[r], nan_group, missing, between)
    return out


def _fill_missing(text: str, nan_group: str, missing: str, between: str | None) -> str:
    """`text` with each whole 'nan' group (never part of a number) written as `missing`."""
    if between is None:
        return text.replace(nan_group, missing)
    cells = text.split(between)
    return between.join(missing if cell == nan_group else cell for cell in cells)
