"""Batches of small systems against numpy's LAPACK."""

from __future__ import annotations

import numpy as np
import pytest

from chromocap.core.linalg import solve_symmetric_3x3


@pytest.mark.parametrize("count", [1, 12, 500])  # LAPACK's batch size and Cramer's
def test_symmetric_3x3_systems_are_solved(count, rng):
    half = rng.normal(size=(count, 3, 3))
    m = half @ half.transpose(0, 2, 1) + 0.1 * np.eye(3)
    b = rng.normal(size=(count, 3)) * 1000
    assert np.allclose(solve_symmetric_3x3(m, b), np.linalg.solve(m, b[..., None])[..., 0], rtol=1e-8, atol=1e-8)


@pytest.mark.parametrize("count", [2, 500])
def test_a_singular_system_has_no_finite_answer_and_spoils_no_other(count, rng):
    half = rng.normal(size=(count, 3, 3))
    m = half @ half.transpose(0, 2, 1) + 0.1 * np.eye(3)
    m[0] = [[1.0, 2.0, 3.0], [2.0, 4.0, 6.0], [3.0, 6.0, 10.0]]  # rows 1 and 2 parallel
    b = rng.normal(size=(count, 3))
    x = solve_symmetric_3x3(m, b)
    assert not np.isfinite(x[0]).all()
    assert np.allclose(x[1:], np.linalg.solve(m[1:], b[1:, :, None])[..., 0])
