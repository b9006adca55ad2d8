"""Many small linear systems at once.

numpy's batched LAPACK solve costs little per call but much per system; a
whole take's thousands of 3x3 systems (triangulated joints, fitted circles)
are cheaper as a handful of whole-array products by Cramer's rule, while a
frame's dozen are cheaper through LAPACK.
"""

from __future__ import annotations

import numpy as np

_LAPACK_BELOW = 100
"""Systems in a batch below which LAPACK's one call beats Cramer's thirty whole-array operations."""

try:  # the stacked LAPACK solver itself: np.linalg.solve's checks around it cost twice its own time
    from numpy.linalg import _umath_linalg

    _stacked_solve = _umath_linalg.solve1
except (ImportError, AttributeError):  # pragma: no cover (a numpy without it)
    _stacked_solve = None


def solve_symmetric_3x3(m: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Solve m @ x = b for a batch of symmetric 3x3 systems.

    m : (N, 3, 3) symmetric; b : (N, 3). Returns x (N, 3), not finite where
    a system is singular.
    """
    if len(m) < _LAPACK_BELOW:
        if _stacked_solve is not None:
            with np.errstate(all="ignore"):  # a singular system comes out NaN, the others solved
                return _stacked_solve(m, b, signature="dd->d")
        try:
            return np.linalg.solve(m, b[..., None])[..., 0]
        except np.linalg.LinAlgError:  # one exactly singular system fails the whole call
            pass
    m00, m01, m02 = m[..., 0, 0], m[..., 0, 1], m[..., 0, 2]
    m11, m12, m22 = m[..., 1, 1], m[..., 1, 2], m[..., 2, 2]
    # Cofactors of the symmetric matrix (the adjugate is symmetric too).
    c00 = m11 * m22 - m12 * m12
    c01 = m02 * m12 - m01 * m22
    c02 = m01 * m12 - m02 * m11
    c11 = m00 * m22 - m02 * m02
    c12 = m01 * m02 - m00 * m12
    c22 = m00 * m11 - m01 * m01
    det = m00 * c00 + m01 * c01 + m02 * c02
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.stack([
            (c00 * b0 + c01 * b1 + c02 * b2) / det,
            (c01 * b0 + c11 * b1 + c12 * b2) / det,
            (c02 * b0 + c12 * b1 + c22 * b2) / det,
        ], -1)
