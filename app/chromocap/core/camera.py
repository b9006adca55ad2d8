"""Pinhole cameras with OpenCV's distortion model, shaped like aniposelib's.

A world point X (millimetres) maps to camera coordinates ``R @ X + t``; the
camera looks along its +z axis with image x to the right and y down. Pixels
are raw (distorted) image coordinates with the origin at the centre of the
top-left pixel.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

PAPER_DISTANCES_MM = np.array([600, 1200, 1800, 2400, 3000, 3600, 4200, 4800], float)
PAPER_WIDTH_PX = np.array([391, 190, 120, 90, 73, 60, 53, 45], float)
PAPER_HEIGHT_PX = np.array([363, 186, 123, 94, 75, 63, 54, 48], float)
PAPER_OBJECT_WIDTH_MM = 270.0
PAPER_OBJECT_HEIGHT_MM = 280.0


def _distort(x: np.ndarray, y: np.ndarray, k1, k2, p1, p2, k3) -> tuple[np.ndarray, np.ndarray]:
    """OpenCV's lens model: ideal normalised coordinates -> distorted normalised coordinates
    (the coefficients are numbers, or arrays that broadcast against x and y)."""
    r2 = x * x + y * y
    radial = 1 + r2 * (k1 + r2 * (k2 + r2 * k3))
    return x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x), y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y


def rodrigues_to_matrix(rvec: np.ndarray) -> np.ndarray:
    """(3, 3) rotation matrix of a Rodrigues vector (axis times angle in radians)."""
    rvec = np.asarray(rvec, float).reshape(3)
    angle = float(np.linalg.norm(rvec))
    if angle < 1e-12:
        return np.eye(3)
    k = rvec / angle
    kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(angle) * kx + (1 - np.cos(angle)) * (kx @ kx)


def matrix_to_rodrigues(matrix: np.ndarray) -> np.ndarray:
    """Rodrigues vector (3,) of a rotation matrix."""
    m = np.asarray(matrix, float)
    cos_angle = np.clip((np.trace(m) - 1) / 2, -1.0, 1.0)
    angle = np.arccos(cos_angle)
    if angle < 1e-12:
        return np.zeros(3)
    if np.pi - angle < 1e-6:
        # Near 180 degrees the antisymmetric part vanishes: use the symmetric one.
        axis = np.sqrt(np.maximum((np.diag(m) + 1) / 2, 0))
        signs = np.sign([m[0, 1] + m[1, 0], m[0, 2] + m[2, 0], m[1, 2] + m[2, 1]])
        if axis[0] > 1e-6:
            axis[1] *= signs[0] or 1
            axis[2] *= signs[1] or 1
        else:
            axis[2] *= signs[2] or 1
        return axis / np.linalg.norm(axis) * angle
    axis = np.array([m[2, 1] - m[1, 2], m[0, 2] - m[2, 0], m[1, 0] - m[0, 1]]) / (2 * np.sin(angle))
    return axis * angle


@dataclass(frozen=True)
class Camera:
    """One calibrated camera (aniposelib's `calibration.toml` fields).

    size : (width, height) in pixels.
    matrix : (3, 3) intrinsics, pixels.
    distortion : (5,) OpenCV k1 k2 p1 p2 k3.
    rotation : (3,) Rodrigues vector, world to camera.
    translation : (3,) millimetres, world to camera.
    """

    name: str
    size: tuple[int, int]
    matrix: np.ndarray
    distortion: np.ndarray = field(default_factory=lambda: np.zeros(5))
    rotation: np.ndarray = field(default_factory=lambda: np.zeros(3))
    translation: np.ndarray = field(default_factory=lambda: np.zeros(3))

    def __post_init__(self) -> None:
        matrix = np.asarray(self.matrix, float).reshape(3, 3)
        distortion = np.zeros(5)
        given = np.asarray(self.distortion, float).ravel()
        if given.size > 5:
            raise ValueError("distortion takes at most 5 coefficients (k1 k2 p1 p2 k3)")
        distortion[: given.size] = given
        object.__setattr__(self, "matrix", matrix)
        object.__setattr__(self, "distortion", distortion)
        object.__setattr__(self, "rotation", np.asarray(self.rotation, float).reshape(3))
        object.__setattr__(self, "translation", np.asarray(self.translation, float).reshape(3))
        object.__setattr__(self, "size", (int(self.size[0]), int(self.size[1])))
        object.__setattr__(self, "_rotation_matrix", rodrigues_to_matrix(self.rotation))

    @classmethod
    def looking_at(
        cls, name: str, position: np.ndarray, target: np.ndarray, focal_px: float,
        size: tuple[int, int] = (640, 480), distortion: np.ndarray | None = None,
        roll_deg: float = 0.0,
    ) -> Camera:
        """A camera at `position` (mm) whose optical axis passes through `target`.

        The image's x axis stays horizontal (world Z up) unless `roll_deg` turns it.
        """
        position = np.asarray(position, float)
        forward = np.asarray(target, float) - position
        forward /= np.linalg.norm(forward)
        right = np.cross(forward, [0.0, 0.0, 1.0])
        if np.linalg.norm(right) < 1e-9:
            raise ValueError("a camera looking straight up or down needs another constructor")
        right /= np.linalg.norm(right)
        down = np.cross(forward, right)
        roll = np.deg2rad(roll_deg)
        right, down = (np.cos(roll) * right + np.sin(roll) * down,
                       -np.sin(roll) * right + np.cos(roll) * down)
        rot = np.stack([right, down, forward])
        matrix = np.array([[focal_px, 0, (size[0] - 1) / 2], [0, focal_px, (size[1] - 1) / 2], [0, 0, 1]])
        return cls(
            name, size, matrix, np.zeros(5) if distortion is None else distortion,
            matrix_to_rodrigues(rot), -rot @ position,
        )

    @property
    def rotation_matrix(self) -> np.ndarray:
        """(3, 3) world-to-camera rotation."""
        return self._rotation_matrix

    @property
    def position(self) -> np.ndarray:
        """(3,) camera centre in world millimetres."""
        return -self.rotation_matrix.T @ self.translation

    def to_camera(self, points: np.ndarray) -> np.ndarray:
        """(N, 3) world millimetres -> (N, 3) camera coordinates."""
        return np.asarray(points, float) @ self.rotation_matrix.T + self.translation

    def distort_normalized(self, xy: np.ndarray) -> np.ndarray:
        """(N, 2) ideal normalised coordinates (x/z, y/z) -> (N, 2) raw pixels."""
        xd, yd = _distort(xy[..., 0], xy[..., 1], *self.distortion)
        m = self.matrix
        return np.stack([m[0, 0] * xd + m[0, 1] * yd + m[0, 2], m[1, 1] * yd + m[1, 2]], -1)

    def project(self, points: np.ndarray) -> np.ndarray:
        """(N, 3) world millimetres -> (N, 2) raw pixels; NaN for points behind the camera."""
        cam = self.to_camera(points)
        z = cam[..., 2:3]
        with np.errstate(divide="ignore", invalid="ignore"):
            xy = np.where(z > 1e-6, cam[..., :2] / z, np.nan)
        return self.distort_normalized(xy)

    def undistort_points(self, pixels: np.ndarray, iterations: int = 20) -> np.ndarray:
        """(N, 2) raw pixels -> (N, 2) ideal normalised coordinates (x/z, y/z).

        Inverts the distortion by fixed-point iteration (as OpenCV does), run
        long enough to converge for the lenses of ordinary cameras.
        """
        pixels = np.asarray(pixels, float)
        m = self.matrix
        yd = (pixels[..., 1] - m[1, 2]) / m[1, 1]
        xd = (pixels[..., 0] - m[0, 2] - m[0, 1] * yd) / m[0, 0]
        k1, k2, p1, p2, k3 = self.distortion
        if not self.distortion.any():
            return np.stack([xd, yd], -1)
        x, y = xd.copy(), yd.copy()
        for _ in range(iterations):
            r2 = x * x + y * y
            radial = 1 + r2 * (k1 + r2 * (k2 + r2 * k3))
            dx = 2 * p1 * x * y + p2 * (r2 + 2 * x * x)
            dy = p1 * (r2 + 2 * y * y) + 2 * p2 * x * y
            x_next = (xd - dx) / radial
            y_next = (yd - dy) / radial
            moved = np.nanmax(np.abs(x_next - x) + np.abs(y_next - y), initial=0.0)
            x, y = x_next, y_next
            if moved < 1e-13:  # converged (well below a millionth of a pixel)
                break
        return np.stack([x, y], -1)

    def ray_directions(self, normalized: np.ndarray) -> np.ndarray:
        """(N, 3) unit vectors in the world frame along the rays through (N, 2) ideal normalised
        coordinates (`undistort_points`); each ray starts at `position`."""
        rays = np.concatenate([normalized, np.ones((len(normalized), 1))], axis=1) @ self.rotation_matrix
        return rays / np.linalg.norm(rays, axis=1, keepdims=True)

    def frustum(self, depth_mm: float = 600.0) -> np.ndarray:
        """(16, 3) world millimetres: 8 line segments (start, end pairs) outlining what the camera
        sees out to `depth_mm`: from its centre to the image corners, and the corners' rectangle."""
        w, h = self.size
        corners = np.array([[-0.5, -0.5], [w - 0.5, -0.5], [w - 0.5, h - 0.5], [-0.5, h - 0.5]])
        rays = np.concatenate([self.undistort_points(corners), np.ones((4, 1))], axis=1) * depth_mm
        far = rays @ self.rotation_matrix + self.position  # R^T (d ray) + C
        centre = np.repeat(self.position[None], 4, axis=0)
        spokes = np.stack([centre, far], axis=1)
        rim = np.stack([far, np.roll(far, -1, axis=0)], axis=1)
        return np.concatenate([spokes, rim]).reshape(-1, 3)

    def in_image(self, pixels: np.ndarray, margin: float = 0.0) -> np.ndarray:
        """(N,) bool: pixel coordinates inside the image, `margin` pixels from its edges."""
        w, h = self.size
        x, y = pixels[..., 0], pixels[..., 1]
        return (x >= -0.5 + margin) & (x <= w - 0.5 - margin) & (y >= -0.5 + margin) & (y <= h - 0.5 - margin)


@dataclass(frozen=True)
class Rig:
    """Several cameras' parameters stacked, to project into all of them in one pass.

    rotations : (C, 3, 3) world to camera; translations : (C, 3) mm;
    matrices : (C, 3, 3) intrinsics in pixels; distortions : (C, 5) k1 k2 p1 p2 k3.
    """

    rotations: np.ndarray
    translations: np.ndarray
    matrices: np.ndarray
    distortions: np.ndarray

    @classmethod
    def of(cls, cameras: Sequence[Camera] | Rig) -> Rig:
        """The rig of `cameras` (a Rig is returned as it is)."""
        if isinstance(cameras, Rig):
            return cameras
        return cls(
            np.stack([cam.rotation_matrix for cam in cameras]), np.stack([cam.translation for cam in cameras]),
            np.stack([cam.matrix for cam in cameras]), np.stack([cam.distortion for cam in cameras]),
        )

    def __len__(self) -> int:
        return len(self.rotations)

    @cached_property
    def positions(self) -> np.ndarray:
        """(C, 3) camera centres in world millimetres."""
        return -np.einsum("cji,cj->ci", self.rotations, self.translations)

    @cached_property
    def poses(self) -> np.ndarray:
        """(C, 3, 4) [R | t] of each camera."""
        return np.concatenate([self.rotations, self.translations[:, :, None]], axis=2)

    @cached_property
    def _lens(self) -> tuple[np.ndarray, ...]:
        """k1 k2 p1 p2 k3 as (C, 1) columns, to broadcast against (C, N) coordinates."""
        return tuple(self.distortions[:, i, None] for i in range(5))

    def to_cameras(self, points: np.ndarray) -> np.ndarray:
        """(N, 3) world millimetres -> (C, N, 3) each camera's coordinates."""
        return np.matmul(np.asarray(points, float), self.rotations.transpose(0, 2, 1)) + self.translations[:, None, :]

    def project(self, points: np.ndarray) -> np.ndarray:
        """(N, 3) world millimetres -> (C, N, 2) raw pixels, as `Camera.project` in each camera."""
        local = self.to_cameras(points)
        z = local[..., 2:3]
        with np.errstate(divide="ignore", invalid="ignore"):
            xy = np.where(z > 1e-6, local[..., :2] / z, np.nan)
        # `_distort` with x and y together: half the operations, which is what a few points cost.
        k1, k2, _, _, k3 = (k[:, :, None] for k in self._lens)
        r2 = (xy * xy).sum(axis=-1, keepdims=True)
        radial = 1 + r2 * (k1 + r2 * (k2 + r2 * k3))
        twice_p, p_swapped = self._tangential
        distorted = xy * radial + twice_p * (xy[..., :1] * xy[..., 1:]) + p_swapped * (r2 + 2 * xy * xy)
        return self._to_pixels(distorted)

    def _to_pixels(self, distorted: np.ndarray) -> np.ndarray:
        """(C, N, 2) distorted normalised coordinates -> (C, N, 2) raw pixels."""
        return distorted @ self._focal_rows + self.matrices[:, None, :2, 2]

    @cached_property
    def _tangential(self) -> tuple[np.ndarray, np.ndarray]:
        """(2 p1, 2 p2) and (p2, p1) as (C, 1, 2): the lens' tangential terms of x and y together."""
        p = self.distortions[:, None, 2:4]
        return 2 * p, p[..., ::-1]

    @cached_property
    def _focal_rows(self) -> np.ndarray:
        """(C, 2, 2) with (xd, yd) @ it = the pixel offsets from the principal point."""
        return self.matrices[:, :2, :2].transpose(0, 2, 1)

    def project_with_jacobian(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """`project`, with the derivatives of the pixels by the world point.

        points : (N, 3) world millimetres. Returns pixels (C, N, 2), NaN behind a
        camera, and the Jacobian (C, N, 2, 3) in pixels per millimetre (NaN likewise).
        """
        local = self.to_cameras(points)
        with np.errstate(divide="ignore", invalid="ignore"):
            inverse_z = np.where(local[..., 2] > 1e-6, 1.0 / local[..., 2], np.nan)
        x, y = local[..., 0] * inverse_z, local[..., 1] * inverse_z
        k1, k2, p1, p2, k3 = self._lens
        r2 = x * x + y * y
        radial = 1 + r2 * (k1 + r2 * (k2 + r2 * k3))
        d_radial = k1 + r2 * (2 * k2 + 3 * k3 * r2)  # d radial / d r2
        xd = x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x)
        yd = y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y
        # d(xd, yd) / d(x, y)
        cross = 2 * x * y * d_radial + 2 * p1 * x + 2 * p2 * y
        dxd_dx = radial + 2 * x * x * d_radial + 2 * p1 * y + 6 * p2 * x
        dyd_dy = radial + 2 * y * y * d_radial + 6 * p1 * y + 2 * p2 * x
        m = self.matrices
        fx, skew, fy = m[:, 0, 0, None], m[:, 0, 1, None], m[:, 1, 1, None]
        # d(u, v) / d(x, y): the intrinsics after the lens.
        du_dx, du_dy = fx * dxd_dx + skew * cross, fx * cross + skew * dyd_dy
        dv_dx, dv_dy = fy * cross, fy * dyd_dy
        # d(x, y) / d(local) = [[1/z, 0, -x/z], [0, 1/z, -y/z]]; then d(local) / d(world) = R.
        rows = np.stack([
            np.stack([du_dx, du_dy, -(du_dx * x + du_dy * y)], -1),
            np.stack([dv_dx, dv_dy, -(dv_dx * x + dv_dy * y)], -1),
        ], -2) * inverse_z[..., None, None]  # (C, N, 2, 3) by camera coordinates
        # One (2N, 3) @ (3, 3) product per camera: a stack of 2N tiny ones costs ten times as much.
        count_c, count = rows.shape[:2]
        by_world = (rows.reshape(count_c, 2 * count, 3) @ self.rotations).reshape(count_c, count, 2, 3)
        return self._to_pixels(np.stack([xd, yd], -1)), by_world


def fit_paper_focal_length(min_distance_mm: float = 1200.0) -> float:
    """Pinhole focal length (px) that best fits the thesis' size-vs-distance tables.

    Uses both tables from `min_distance_mm` on and minimises the relative size
    error: the focal length f with ``f * size_mm / distance ~= size_px``.
    """
    use = min_distance_mm <= PAPER_DISTANCES_MM
    ratios = np.concatenate([
        PAPER_OBJECT_WIDTH_MM / (PAPER_DISTANCES_MM[use] * PAPER_WIDTH_PX[use]),
        PAPER_OBJECT_HEIGHT_MM / (PAPER_DISTANCES_MM[use] * PAPER_HEIGHT_PX[use]),
    ])
    return float(ratios.sum() / (ratios**2).sum())


def ring_layout(
    focal_px: float, count: int = 3, radius_mm: float = 3000.0, height_mm: float = 1200.0,
    aim_height_mm: float | None = None, size: tuple[int, int] = (640, 480),
    distortion: np.ndarray | None = None, first_angle_deg: float = 0.0,
) -> list[Camera]:
    """`count` cameras evenly spaced on a circle, all aimed at its centre.

    Camera 1 stands at `first_angle_deg` (0 = the +X axis), the others follow
    anticlockwise seen from above. Cameras aim at (0, 0, aim_height_mm), by
    default their own height (horizontal optical axes, as in the thesis).
    """
    aim = height_mm if aim_height_mm is None else aim_height_mm
    cameras = []
    for i in range(count):
        angle = np.deg2rad(first_angle_deg + 360.0 * i / count)
        position = np.array([radius_mm * np.cos(angle), radius_mm * np.sin(angle), height_mm])
        cameras.append(Camera.looking_at(f"cam{i + 1}", position, [0.0, 0.0, aim], focal_px, size, distortion))
    return cameras


def paper_layout() -> list[Camera]:
    """The thesis rig (SPEC 1.4): three horizontal 640x480 cameras 120 degrees apart,
    3000 mm from the centre, 1200 mm high, with the focal length fitted to its tables."""
    return ring_layout(fit_paper_focal_length())


@dataclass(frozen=True)
class RingRig:
    """A ring of cameras described with a tape measure: what to write as calibration.toml
    when a rig has not been calibrated.

    count : cameras, evenly spaced on the circle.
    radius_mm : distance of each lens from the centre of the floor, horizontally.
    height_mm : lens height above the floor.
    aim_height_mm : the height at the centre the cameras aim at (= height_mm: level).
    focal_px : focal length in pixels at an image `width_px` wide.
    first_angle_deg : azimuth of camera 1 (0 = on the +X axis), the others anticlockwise.
    width_px : image width `focal_px` refers to; other sizes scale it.
    """

    count: int = 3
    radius_mm: float = 3000.0
    height_mm: float = 1200.0
    aim_height_mm: float = 1200.0
    focal_px: float = 808.0
    first_angle_deg: float = 0.0
    width_px: int = 640

    def __post_init__(self) -> None:
        if self.count < 2:
            raise ValueError("a rig needs at least two cameras")
        if self.radius_mm <= 0 or self.focal_px <= 0 or self.width_px <= 0:
            raise ValueError("radius, focal length and image width must be positive")

    @staticmethod
    def focal_from_lens(focal_mm: float, sensor_width_mm: float, width_px: int) -> float:
        """Focal length in pixels of a `focal_mm` lens on a sensor `sensor_width_mm` wide."""
        if focal_mm <= 0 or sensor_width_mm <= 0:
            raise ValueError("focal length and sensor width must be positive")
        return focal_mm / sensor_width_mm * width_px

    def cameras(self, size: tuple[int, int]) -> list[Camera]:
        """The rig's cameras for images of `size` (width, height), without lens distortion."""
        return ring_layout(self.focal_px * size[0] / self.width_px, count=self.count, radius_mm=self.radius_mm,
                           height_mm=self.height_mm, aim_height_mm=self.aim_height_mm, size=size,
                           first_angle_deg=self.first_angle_deg)


PRESET_RIGS: dict[str, RingRig] = {
    "thesis": RingRig(focal_px=round(fit_paper_focal_length(), 1)),
    "wide": RingRig(aim_height_mm=950.0, focal_px=560.0),
}
"""thesis: the thesis' rig (SPEC 1.4) with the focal length fitted to its size tables;
wide: the same ring with a wide 560 px lens aimed slightly down, which sees the whole body."""
