"""A camera's lens from a printed board held in front of it: ChArUco or checkerboard corners.

Per camera, on its own: the board's corners are found in each frame with
sub-pixel precision; blurred frames and near-duplicate views are skipped, the
views are chosen to cover the image, and `cv2.calibrateCamera` fits focal
lengths, principal point and k1 k2 p1 p2 (k3 too when the views support it);
views the fit contradicts are dropped and the fit is repeated.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

import cv2
import numpy as np

BOARD_TYPES = ("charuco", "checkerboard")

MIN_CORNERS = 8
"""A view with fewer corners found says little about the lens."""

MIN_VIEWS = 6
"""Fewer usable views cannot pin down focal length, principal point and distortion."""

MAX_VIEWS = 40
"""Enough views to cover the image; more only slow the fit."""

DUPLICATE_PX = 15.0
"""A view whose corners moved less than this (median) since a kept view adds nothing."""

MIN_SHARPNESS = 20.0
"""Variance of the Laplacian over the board below this: a blurred view, whose corners drift."""

OUTLIER_FACTOR = 3.0
"""A view erring by more than this times the median view error (and over 1 px) is dropped."""

COVERAGE_GRID = (8, 6)
"""Cells across and down the image, for choosing views that cover it and for the report."""


class BoardError(ValueError):
    """The board footage cannot give a lens: board never found, too few views."""


@dataclass(frozen=True)
class BoardSpec:
    """The printed board (SPEC 5 `[calibration.board]`).

    squares : (across, down). For a checkerboard the inner corners are one fewer each way.
    """

    type: str = "charuco"
    squares: tuple[int, int] = (7, 5)
    square_mm: float = 120.0
    marker_mm: float = 90.0
    dictionary: str = "DICT_4X4_50"

    def __post_init__(self) -> None:
        if self.type not in BOARD_TYPES:
            raise ValueError(f"board type must be one of {', '.join(BOARD_TYPES)}, not {self.type!r}")
        if min(self.squares) < 3 or self.square_mm <= 0:
            raise ValueError("a board needs at least 3 x 3 squares of positive size")
        if self.type == "charuco":
            if not 0 < self.marker_mm < self.square_mm:
                raise ValueError("marker_mm must be positive and smaller than square_mm")
            if not hasattr(cv2.aruco, self.dictionary):
                raise ValueError(f"unknown aruco dictionary {self.dictionary!r}")

    def charuco(self) -> cv2.aruco.CharucoBoard:
        dictionary = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, self.dictionary))
        return cv2.aruco.CharucoBoard(tuple(self.squares), self.square_mm, self.marker_mm, dictionary)

    def corners_mm(self) -> np.ndarray:
        """(N, 3) every inner corner on the board, millimetres, in corner-id order (z = 0)."""
        if self.type == "charuco":
            return np.asarray(self.charuco().getChessboardCorners(), float).reshape(-1, 3)
        across, down = self.squares[0] - 1, self.squares[1] - 1
        xs, ys = np.meshgrid(np.arange(1, across + 1), np.arange(1, down + 1))
        return np.stack([xs.ravel(), ys.ravel(), np.zeros(xs.size)], -1) * self.square_mm

    def image(self, pixels_per_mm: float) -> np.ndarray:
        """The board as printed, (H, W) uint8, one square `square_mm * pixels_per_mm` pixels wide."""
        size = (int(round(self.squares[0] * self.square_mm * pixels_per_mm)),
                int(round(self.squares[1] * self.square_mm * pixels_per_mm)))
        if self.type == "charuco":
            return self.charuco().generateImage(size, marginSize=0)
        cell = self.square_mm * pixels_per_mm
        ys, xs = np.mgrid[0: size[1], 0: size[0]]
        dark = ((xs // cell).astype(int) + (ys // cell).astype(int)) % 2 == 0
        return np.where(dark, 0, 255).astype(np.uint8)


@dataclass(frozen=True)
class BoardView:
    """The board's corners found in one frame.

    frame : video frame index; ids : (N,) corner ids (indices into `BoardSpec.corners_mm`);
    pixels : (N, 2) raw pixels, sub-pixel.
    """

    frame: int
    ids: np.ndarray
    pixels: np.ndarray


def find_corners(frame: np.ndarray, spec: BoardSpec, frame_index: int = 0) -> BoardView | None:
    """The board's corners in a BGR frame, or None when too few are found or the view is blurred."""
    grey = cv2.cvtColor(frame, cv2.COLOR_BGR2GRAY) if frame.ndim == 3 else frame
    if spec.type == "charuco":
        corners, ids, _, _ = cv2.aruco.CharucoDetector(spec.charuco()).detectBoard(grey)
        if corners is None or ids is None or len(ids) < MIN_CORNERS:
            return None
        pixels, found = np.asarray(corners, float).reshape(-1, 2), np.asarray(ids).ravel()
    else:
        pattern = (spec.squares[0] - 1, spec.squares[1] - 1)
        ok, corners = cv2.findChessboardCornersSB(grey, pattern, flags=cv2.CALIB_CB_NORMALIZE_IMAGE)
        if not ok:  # the sector-based finder is pickier about small boards; the classic one, refined
            ok, corners = cv2.findChessboardCorners(
                grey, pattern, flags=cv2.CALIB_CB_ADAPTIVE_THRESH | cv2.CALIB_CB_NORMALIZE_IMAGE)
            if not ok:
                return None
            corners = cv2.cornerSubPix(grey, corners, (5, 5), (-1, -1),
                                       (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 40, 0.01))
        pixels, found = np.asarray(corners, float).reshape(-1, 2), np.arange(pattern[0] * pattern[1])
    x0, y0 = np.floor(pixels.min(axis=0)).astype(int)
    x1, y1 = np.ceil(pixels.max(axis=0)).astype(int) + 1
    patch = grey[max(y0, 0): y1, max(x0, 0): x1]
    if patch.size == 0 or cv2.Laplacian(patch, cv2.CV_64F).var() < MIN_SHARPNESS:
        return None
    return BoardView(frame_index, found, pixels)


def _coverage_cells(view: BoardView, size: tuple[int, int]) -> set[tuple[int, int]]:
    cells = np.floor(view.pixels / np.array(size) * np.array(COVERAGE_GRID)).astype(int)
    cells = np.clip(cells, 0, np.array(COVERAGE_GRID) - 1)
    return {(int(x), int(y)) for x, y in cells}


def choose_views(views: Iterable[BoardView], size: tuple[int, int], most: int = MAX_VIEWS) -> list[BoardView]:
    """Views that add something, chosen to cover the image: near-duplicates of a kept view are
    skipped; then views are taken greedily by the image cells they newly cover."""
    distinct: list[BoardView] = []
    for view in views:
        duplicate = False
        for kept in distinct:
            common, mine, theirs = np.intersect1d(view.ids, kept.ids, return_indices=True)
            if len(common) >= 0.8 * len(view.ids) and \
                    np.median(np.linalg.norm(view.pixels[mine] - kept.pixels[theirs], axis=1)) < DUPLICATE_PX:
                duplicate = True
                break
        if not duplicate:
            distinct.append(view)
    cells = [_coverage_cells(v, size) for v in distinct]
    chosen: list[int] = []
    covered: set[tuple[int, int]] = set()
    while len(chosen) < min(most, len(distinct)):
        gains = [(len(c - covered), len(v.ids), -i) for i, (c, v) in enumerate(zip(cells, distinct, strict=True))
                 if i not in chosen]
        gain, _, best = max(gains)
        chosen.append(-best)
        covered |= cells[-best]
    return [distinct[i] for i in sorted(chosen)]


@dataclass(frozen=True)
class Lens:
    """A fitted lens.

    matrix : (3, 3) intrinsics, pixels; distortion : (5,) k1 k2 p1 p2 k3.
    rms_px : RMS reprojection error over the views used; views : those views;
    with_k3 : whether k3 was fitted (else held at 0); coverage : share of
    `COVERAGE_GRID` cells some used view's corners fall in.
    """

    matrix: np.ndarray
    distortion: np.ndarray
    rms_px: float
    views: tuple[BoardView, ...]
    with_k3: bool
    coverage: float


def _fit(views: list[BoardView], spec: BoardSpec, size: tuple[int, int], k3: bool,
         ) -> tuple[float, np.ndarray, np.ndarray, np.ndarray]:
    """(rms, matrix, distortion, per-view rms) of cv2.calibrateCamera on `views`."""
    corners = spec.corners_mm()
    objects = [corners[v.ids].astype(np.float32) for v in views]
    images = [v.pixels.astype(np.float32) for v in views]
    flags = 0 if k3 else cv2.CALIB_FIX_K3
    rms, matrix, distortion, rvecs, tvecs = cv2.calibrateCamera(objects, images, size, None, None, flags=flags)
    per_view = []
    for obj, img, r, t in zip(objects, images, rvecs, tvecs, strict=True):
        projected, _ = cv2.projectPoints(obj, r, t, matrix, distortion)
        per_view.append(np.sqrt(np.mean(np.sum((projected.reshape(-1, 2) - img) ** 2, axis=1))))
    return float(rms), matrix, np.asarray(distortion, float).ravel()[:5], np.array(per_view)


def calibrate_lens(views: Iterable[BoardView], spec: BoardSpec, size: tuple[int, int]) -> Lens:
    """Fit a lens to board views of one camera (`size` = (width, height) of its images).

    Raises BoardError when fewer than `MIN_VIEWS` distinct views are left.
    """
    chosen = choose_views(views, size)
    if len(chosen) < MIN_VIEWS:
        raise BoardError(f"only {len(chosen)} distinct board views (at least {MIN_VIEWS} needed): move the board "
                         "over the whole image and tilt it")
    rms, matrix, distortion, per_view = _fit(chosen, spec, size, k3=False)
    keep = per_view <= max(1.0, OUTLIER_FACTOR * np.median(per_view))
    if not keep.all() and keep.sum() >= MIN_VIEWS:
        chosen = [v for v, k in zip(chosen, keep, strict=True) if k]
        rms, matrix, distortion, per_view = _fit(chosen, spec, size, k3=False)
    with_k3 = False
    if len(chosen) >= 2 * MIN_VIEWS:
        # k3 only when the views support it: it must pay for itself, and stay tame.
        rms3, matrix3, distortion3, _ = _fit(chosen, spec, size, k3=True)
        if rms3 < 0.95 * rms and abs(distortion3[4]) < 1.0:
            rms, matrix, distortion, with_k3 = rms3, matrix3, distortion3, True
    covered = set().union(*(_coverage_cells(v, size) for v in chosen))
    coverage = len(covered) / (COVERAGE_GRID[0] * COVERAGE_GRID[1])
    return Lens(matrix, distortion, rms, tuple(chosen), with_k3, coverage)
