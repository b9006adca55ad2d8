"""Synthetic capture footage: real motion, a dark body, shaded fabric balls.

Drives the demo session and the tests. The actor is built from a marker
recording (CSM): the twelve balls sit on the skin at marker positions, and a
body of capsules and spheres between estimated joint centres hides the balls
behind it. Frames are ray-cast through a pinhole canvas with a z-buffer, then
warped through the camera's lens distortion, blurred like optics, and given
sensor noise and small coloured specks.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Iterable, Iterator, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, replace
from functools import cached_property, lru_cache
from itertools import islice
from statistics import NormalDist

import cv2
import numpy as np

from chromocap.core.camera import Camera
from chromocap.core.csm import MarkerMotion, joints_from_markers
from chromocap.core.skeleton import COLOUR_BGR, COLOURS, JOINTS

BALL_RADIUS_MM = 25.0

# Ball joint -> the markers whose mean is the ball centre.
@dataclass(frozen=True)
class Actor:
    """A moving actor: ball centres and body primitives per frame.

    balls : (F, B, 3) ball centres, millimetres: the twelve joints in `skeleton.JOINTS` order
        for an actor, or any other set (a calibration wand, an L-frame) with no body.
    capsules : (F, K, 2, 3) end points of body capsules, millimetres.
    capsule_radii : (K,) millimetres.
    spheres : (F, S, 3) centres of body spheres (the head), millimetres.
    sphere_radii : (S,) millimetres.
    """

    balls: np.ndarray
    capsules: np.ndarray
    capsule_radii: np.ndarray
    spheres: np.ndarray
    sphere_radii: np.ndarray

    @property
    def frame_count(self) -> int:
        return self.balls.shape[0]


def _unit(v: np.ndarray) -> np.ndarray:
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return v / np.where(n > 1e-9, n, 1.0)


def _perpendicular(v: np.ndarray, axis: np.ndarray) -> np.ndarray:
    """Component of v perpendicular to the unit vectors `axis` (both (F, 3))."""
    return v - np.sum(v * axis, -1, keepdims=True) * axis


ACTOR_MARKERS = (
    "LFHD", "LBHD", "RFHD", "RBHD", "C7", "CLAV", "LFWT", "LBWT", "RFWT", "RBWT",
    *(f"{side}{name}" for side in "LR" for name in ("SHO", "ELB", "WRI", "FIN", "KNE", "KNI", "ANK", "HEL", "TOE")),
)
"""The markers an actor is built from (Vicon-style names, as in the shared CSM takes)."""


def check_actor_markers(motion: MarkerMotion) -> None:
    """Raise ValueError naming the markers of `ACTOR_MARKERS` the recording lacks."""
    missing = [name for name in ACTOR_MARKERS if name not in motion.markers]
    if missing:
        raise ValueError(f"the take lacks the markers {' '.join(missing)} needed to build an actor")


def actor_from_markers(motion: MarkerMotion) -> Actor:
    """Build an actor from a marker recording with the usual Vicon-style names.

    Raises ValueError naming the markers of `ACTOR_MARKERS` the recording lacks.
    """
    check_actor_markers(motion)
    m = motion.marker
    balls = joints_from_markers(motion)
    pelvis = np.mean([m("LFWT"), m("LBWT"), m("RFWT"), m("RBWT")], axis=0)
    neck = (m("C7") + m("CLAV")) / 2
    head = np.mean([m("LFHD"), m("LBHD"), m("RFHD"), m("RBHD")], axis=0)
    up = _unit(neck - pelvis)
    mid_spine = pelvis + 0.5 * (neck - pelvis)
    capsules: list[tuple[np.ndarray, np.ndarray, float]] = [
        (pelvis, mid_spine, 105.0),
        (mid_spine, neck - 40 * up, 115.0),
        (neck, head - 40 * up, 45.0),
    ]
    # Balls are mounted on the suit: each ball centre stands a little more
    # than a ball radius off the surface of the limb it sits on.
    for side in "LR":
        def outward(p: np.ndarray) -> np.ndarray:
            return _unit(_perpendicular(p - pelvis, up))

        shoulder = m(f"{side}SHO") - 62 * up
        elbow = m(f"{side}ELB") - 55 * outward(m(f"{side}ELB"))
        wrist = m(f"{side}WRI") - 45 * outward(m(f"{side}WRI"))
        hip_ball = balls[:, JOINTS.index(f"{side}HIP")]
        hip = hip_ball - 85 * outward(hip_ball) - 60 * up
        knee = (m(f"{side}KNE") + m(f"{side}KNI")) / 2
        lateral = _unit(m(f"{side}KNE") - m(f"{side}KNI"))
        ankle = m(f"{side}ANK") - 50 * lateral
        capsules += [
            (shoulder, (neck + shoulder) / 2, 42.0),
            (shoulder, elbow, 38.0),
            (elbow, wrist, 29.0),
            (wrist, m(f"{side}FIN"), 24.0),
            (hip, knee, 52.0),
            (knee, ankle, 38.0),
            (m(f"{side}HEL"), m(f"{side}TOE"), 32.0),
        ]
    ends = np.stack([np.stack([a, b], axis=1) for a, b, _ in capsules], axis=1)
    radii = np.array([r for _, _, r in capsules])
    spheres = (head - 20 * up)[:, None, :]
    return Actor(balls, ends, radii, spheres, np.array([100.0]))


def drop_reference_pose(motion: MarkerMotion, jump_mm: float = 60.0) -> MarkerMotion:
    """Remove a leading reference pose (a first frame far from the second).

    Many CSM takes start with a static calibration pose and jump to the motion.
    """
    if len(motion.frames) < 3:
        return motion
    jump = np.nanmean(np.linalg.norm(motion.points[1] - motion.points[0], axis=-1))
    if jump <= jump_mm:
        return motion
    return MarkerMotion(motion.markers, motion.frames[1:], motion.points[1:], motion.rate)


def place_in_volume(motion: MarkerMotion, facing_deg: float = 0.0) -> MarkerMotion:
    """Move a take to the centre of the capture circle, facing `facing_deg` from +X.

    Removes the straight-line travel of the pelvis (a walk becomes a walk on
    the spot, keeping its sway), turns the actor so that on average they face
    the given direction, and sets the pelvis' mean ground position to the origin.
    """
    pts = motion.points.copy()
    names = motion.markers
    pelvis = np.mean([pts[:, names.index(n)] for n in ("LFWT", "LBWT", "RFWT", "RBWT")], axis=0)
    t = np.arange(len(pts), dtype=float)
    design = np.stack([t, np.ones_like(t)], -1)
    coeff, *_ = np.linalg.lstsq(design, pelvis[:, :2], rcond=None)
    trend = design @ coeff
    pts[..., :2] -= trend[:, None, :]
    left = pts[:, names.index("LSHO")] - pts[:, names.index("RSHO")]
    heading_left = np.arctan2(np.nanmean(left[:, 1]), np.nanmean(left[:, 0]))
    # The actor faces 90 degrees clockwise of their left (seen from above).
    heading = heading_left - np.pi / 2
    turn = np.deg2rad(facing_deg) - heading
    c, s = np.cos(turn), np.sin(turn)
    rot = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    pts = pts @ rot.T
    return MarkerMotion(motion.markers, motion.frames, pts, motion.rate)


def tip_over(motion: MarkerMotion, start: int, duration: int, axis_deg: float = 0.0) -> MarkerMotion:
    """Tip the actor over onto the floor, as in a fall, from frame `start`.

    The body rotates by up to 90 degrees about a horizontal axis through the
    lowest point of the feet, whose direction is `axis_deg` from +X, easing in
    over `duration` frames, then stays down; it is lifted so no marker goes
    below the floor.
    """
    pts = motion.points.copy()
    count = len(pts)
    progress = np.clip((np.arange(count) - start) / max(duration, 1), 0.0, 1.0)
    angle = (np.pi / 2) * (0.5 - 0.5 * np.cos(np.pi * progress))
    axis = np.array([np.cos(np.deg2rad(axis_deg)), np.sin(np.deg2rad(axis_deg)), 0.0])
    pivot = np.nanmean(pts, axis=1)
    pivot[:, 2] = 0.0
    for f in range(count):
        k = axis
        kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
        rot = np.eye(3) + np.sin(angle[f]) * kx + (1 - np.cos(angle[f])) * (kx @ kx)
        pts[f] = (pts[f] - pivot[f]) @ rot.T + pivot[f]
        low = np.nanmin(pts[f, :, 2])
        floor = 30.0
        if low < floor:
            pts[f, :, 2] += floor - low
    return MarkerMotion(motion.markers, motion.frames, pts, motion.rate)


def ping_pong(motion: MarkerMotion, frame_count: int) -> MarkerMotion:
    """Lengthen a take to `frame_count` frames by playing it forwards and backwards."""
    n = len(motion.frames)
    if n >= frame_count:
        idx = np.arange(frame_count)
    else:
        period = 2 * (n - 1)
        k = np.arange(frame_count) % period
        idx = np.where(k < n, k, period - k)
    return MarkerMotion(motion.markers, motion.frames[0] + np.arange(frame_count),
                        motion.points[idx], motion.rate)


RIGID_SPREAD = 0.06
"""Two markers whose distance varies by at most this share of it (standard deviation over mean) through each of
two chained takes ride one segment of the body, which the blend between the takes keeps (`chain_takes`)."""
RIGID_ROUNDS = 60
"""Rounds of moving the blend's markers back towards their segments' lengths (each marker by the mean of what its
segments ask): a forearm the straight blend shortened from 255 to 98 mm (random rig 275) now goes smoothly from the
first recording's 255 mm to the second's 290."""


def _rigid_pairs(before: np.ndarray, after: np.ndarray) -> np.ndarray:
    """(P, 2) marker indices of the pairs that keep their distance (`RIGID_SPREAD`) through both takes (F, M, 3)."""
    first, second = np.triu_indices(before.shape[1], k=1)
    rigid = np.ones(len(first), bool)
    for points in (before, after):
        distance = np.linalg.norm(points[:, first] - points[:, second], axis=-1)  # (F, P), NaN where a marker drops
        known = np.isfinite(distance)
        count = np.maximum(known.sum(axis=0), 1)
        mean = np.where(known, distance, 0.0).sum(axis=0) / count
        spread = np.sqrt((np.where(known, distance - mean, 0.0) ** 2).sum(axis=0) / count)
        rigid &= (known.sum(axis=0) > 1) & (spread <= RIGID_SPREAD * mean)
    return np.stack([first[rigid], second[rigid]], axis=1)


def _blend(before: np.ndarray, after: np.ndarray, frame_count: int) -> np.ndarray:
    """(frame_count, M, 3) frames going from the last of `before` (F, M, 3) to the first of `after`: each marker
    moved along a straight line, then the markers that ride one segment moved back to its length (the straight
    blend of an arm swinging the other way shortens it: no body does that)."""
    weights = np.linspace(0.0, 1.0, frame_count + 2)[1:-1, None, None]
    start, end = before[-1], after[0]
    blend = (1 - weights) * start + weights * end
    pairs = _rigid_pairs(before, after)
    if not len(pairs) or not frame_count:
        return blend
    lengths = ((1 - weights[..., 0]) * np.linalg.norm(start[pairs[:, 0]] - start[pairs[:, 1]], axis=-1)
               + weights[..., 0] * np.linalg.norm(end[pairs[:, 0]] - end[pairs[:, 1]], axis=-1))  # (B, P)
    held = np.bincount(pairs.ravel(), minlength=blend.shape[1]).astype(float)[None, :, None]
    for _ in range(RIGID_ROUNDS):
        along = blend[:, pairs[:, 1]] - blend[:, pairs[:, 0]]  # (B, P, 3)
        distance = np.linalg.norm(along, axis=-1)
        with np.errstate(invalid="ignore", divide="ignore"):
            pull = np.nan_to_num(0.5 * (distance - lengths) / distance)[..., None] * along
        moves = np.zeros(blend.shape)
        np.add.at(moves, (slice(None), pairs[:, 0]), pull)
        np.add.at(moves, (slice(None), pairs[:, 1]), -pull)
        blend += np.divide(moves, held, out=np.zeros(moves.shape), where=held > 0)
    return blend


def chain_takes(motions: Sequence[MarkerMotion], frame_count: int, blend_frames: int = 12,
                facings_deg: Sequence[float] | None = None) -> MarkerMotion:
    """One long take that never repeats: `motions` played one after another, each
    moved to the centre of the volume (facing `facings_deg[i]`, default 0) and
    blended into the next over `blend_frames` frames, as an actor going from one
    move to the next. Markers are those every take has, in the first take's order.
    Only when the takes together are shorter than `frame_count` does it loop
    (forwards and backwards).
    """
    shared = [m for m in motions[0].markers if all(m in other.markers for other in motions[1:])]
    facings = list(facings_deg) if facings_deg is not None else [0.0] * len(motions)
    pieces: list[np.ndarray] = []
    for motion, facing in zip(motions, facings, strict=True):
        placed = place_in_volume(drop_reference_pose(motion), facing)
        points = placed.points[:, [placed.markers.index(m) for m in shared]]
        if pieces:
            pieces.append(_blend(pieces[-1], points, blend_frames))
        pieces.append(points)
    chained = np.concatenate(pieces)
    base = motions[0]
    motion = MarkerMotion(tuple(shared), base.frames[0] + np.arange(len(chained)), chained, base.rate)
    return ping_pong(motion, frame_count)


@dataclass(frozen=True)
class RenderStyle:
    """Lighting and noise of synthetic footage (BGR intensities 0..255)."""

    light_direction: tuple[float, float, float] = (0.25, 0.15, 1.0)
    ambient: float = 0.3
    body_bgr: tuple[float, float, float] = (26.0, 23.0, 22.0)
    background_bgr: tuple[float, float, float] = (8.0, 8.0, 9.0)
    noise_sigma: float = 2.5
    blur_sigma: float = 0.7
    specks_per_frame: int = 12
    ball_colours: tuple[tuple[float, float, float], ...] = tuple(
        tuple(float(v) for v in COLOUR_BGR[c]) for c in COLOURS
    )


@dataclass(frozen=True)
class RenderedFrame:
    """One synthetic camera frame with its ground truth.

    image : (H, W, 3) uint8 BGR.
    ball_centres : (12, 2) projected ball centres, raw pixels.
    visible_fraction : (12,) share of each ball's disk left unhidden and in the image.
    """

    image: np.ndarray
    ball_centres: np.ndarray
    visible_fraction: np.ndarray


_NOISE_LEVELS = np.array([NormalDist().inv_cdf((k + 0.5) / 256) for k in range(256)])
"""The 256 quantiles of a unit normal distribution, one for each value of a random byte."""
_NOISE_LEVELS /= _NOISE_LEVELS.std()


class _Noise:
    """Camera noise of standard deviation sigma, as float32, into arrays kept from frame to frame.

    Each value is the sum of two random bytes' normal quantiles (`_NOISE_LEVELS`), scaled: a normal
    distribution to within its far tails (it reaches 4.1 sigma), drawn in a quarter of the time of
    `rng.standard_normal`, which was half of all the time spent rendering a take."""

    def __init__(self) -> None:
        self._buffers: tuple[np.ndarray, np.ndarray] | None = None
        self._levels: tuple[float, np.ndarray] | None = None

    def draw(self, rng: np.random.Generator, shape: tuple[int, ...], sigma: float) -> np.ndarray:
        """(shape) float32 noise, valid until the next draw."""
        if self._buffers is None or self._buffers[0].shape != shape:
            self._buffers = (np.empty(shape, np.float32), np.empty(shape, np.float32))
        if self._levels is None or self._levels[0] != sigma:
            self._levels = (sigma, (_NOISE_LEVELS * (sigma / np.sqrt(2.0))).astype(np.float32))
        noise, second = self._buffers
        table = self._levels[1]
        count = noise.size
        # The generator's raw 64-bit words, eight bytes each: rng.bytes takes four times as long.
        words = rng.bit_generator.random_raw(-(-2 * count // 8))
        draws = words.view(np.uint8)[:2 * count].reshape(2, 1, count)
        cv2.LUT(draws[0], table, dst=noise.reshape(1, count))
        cv2.LUT(draws[1], table, dst=second.reshape(1, count))
        noise += second
        return noise


def _as_recorded(image: np.ndarray) -> np.ndarray:
    """A float BGR image (H, W, 3) rounded to the nearest uint8 level as a sensor records it
    (the float image is changed in place)."""
    image += 0.5
    np.clip(image, 0, 255, out=image)
    return image.astype(np.uint8)


@lru_cache(maxsize=16)
def _ideal_grid_of(size: tuple[int, int], matrix: bytes, distortion: bytes) -> np.ndarray:
    camera = Camera("grid", size, np.frombuffer(matrix).reshape(3, 3), np.frombuffer(distortion))
    w, h = size
    grid_x, grid_y = np.meshgrid(np.arange(w, dtype=float), np.arange(h, dtype=float))
    ideal = camera.undistort_points(np.stack([grid_x, grid_y], -1).reshape(-1, 2))
    ideal.flags.writeable = False
    return ideal


def _ideal_grid(camera: Camera) -> np.ndarray:
    """(H*W, 2) ideal normalised coordinates of every raw pixel of `camera`, row by row (read-only).
    Kept for the last few lenses: a renderer for each camera of each take would work them out anew,
    a third of a second each."""
    return _ideal_grid_of(camera.size, camera.matrix.tobytes(), camera.distortion.tobytes())


class Renderer:
    """Renders an actor through one camera.

    The lens is handled by ray-casting a pinhole canvas large enough to cover
    the distorted field of view, then remapping it into the raw image.
    """

    def __init__(self, camera: Camera, style: RenderStyle | None = None) -> None:
        self.camera = camera
        self.style = style or RenderStyle()
        w, h = camera.size
        ideal = _ideal_grid(camera)
        m = camera.matrix
        canvas_x = ideal[:, 0] * m[0, 0] + m[0, 2]
        canvas_y = ideal[:, 1] * m[1, 1] + m[1, 2]
        self._pad_x = int(np.ceil(max(0.0, -canvas_x.min(), canvas_x.max() - (w - 1)))) + 2
        self._pad_y = int(np.ceil(max(0.0, -canvas_y.min(), canvas_y.max() - (h - 1)))) + 2
        self._canvas_size = (w + 2 * self._pad_x, h + 2 * self._pad_y)
        self._map_x = (canvas_x + self._pad_x).reshape(h, w).astype(np.float32)
        self._map_y = (canvas_y + self._pad_y).reshape(h, w).astype(np.float32)
        self._focal = (m[0, 0], m[1, 1])
        self._centre = (m[0, 2] + self._pad_x, m[1, 2] + self._pad_y)
        light = np.asarray(self.style.light_direction, float)
        self._light_cam = camera.rotation_matrix @ (light / np.linalg.norm(light))
        self._noise = _Noise()

    @cached_property
    def _directions(self) -> np.ndarray:
        """(H, W, 3) unit ray direction through each canvas pixel (made once: every frame slices it)."""
        width, height = self._canvas_size
        us, vs = np.meshgrid(np.arange(width), np.arange(height))
        d = np.stack([(us - self._centre[0]) / self._focal[0], (vs - self._centre[1]) / self._focal[1],
                      np.ones(us.shape)], -1)
        d /= np.linalg.norm(d, axis=-1, keepdims=True)
        return d

    @cached_property
    def _background(self) -> np.ndarray:
        """(H, W, 3) float32 canvas of the background colour alone (each frame starts from a copy)."""
        width, height = self._canvas_size
        return np.full((height, width, 3), self.style.background_bgr, np.float32)

    @cached_property
    def _facing_light(self) -> np.ndarray:
        """(H, W) each canvas ray's cosine to the light (the shading below needs only that of each normal)."""
        return self._directions @ self._light_cam

    def _rays(self, x0: int, y0: int, x1: int, y1: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Unit ray directions (h, w, 3) for a canvas box, their z component and their cosine to the light."""
        d = self._directions[y0:y1, x0:x1]
        return d, d[..., 2], self._facing_light[y0:y1, x0:x1]

    def _boxes(self, centres_cam: np.ndarray, radii: np.ndarray) -> list[tuple[int, int, int, int] | None]:
        """Canvas box covering each group of spheres: centres_cam (N, K, 3) camera-frame centres, the K of
        group n of radius radii[n]; None for a group with a centre behind or too near the camera, or off
        the canvas. All groups at once (one group at a time took a tenth of a frame's render)."""
        radii = np.asarray(radii, float)[:, None]
        z = centres_cam[..., 2]
        in_front = z > radii + 1.0
        safe_z = np.where(in_front, z, np.inf)
        u = centres_cam[..., 0] / safe_z * self._focal[0] + self._centre[0]
        v = centres_cam[..., 1] / safe_z * self._focal[1] + self._centre[1]
        pad = self._focal[0] * radii / (safe_z - radii) + 2
        width, height = self._canvas_size
        with np.errstate(invalid="ignore"):
            x0 = np.maximum(0, np.floor((u - pad).min(axis=1)))
            y0 = np.maximum(0, np.floor((v - pad).min(axis=1)))
            x1 = np.minimum(width, np.ceil((u + pad).max(axis=1)) + 1)
            y1 = np.minimum(height, np.ceil((v + pad).max(axis=1)) + 1)
        usable = in_front.all(axis=1) & (x1 > x0) & (y1 > y0)
        return [(int(a), int(b), int(c), int(d)) if ok else None
                for a, b, c, d, ok in zip(x0.tolist(), y0.tolist(), x1.tolist(), y1.tolist(), usable.tolist(),
                                          strict=True)]

    @staticmethod
    def _hit_sphere(d: np.ndarray, d_light: np.ndarray, centre: np.ndarray, radius: float, light: np.ndarray,
                    ) -> tuple[np.ndarray, np.ndarray]:
        """Ray parameter of the first hit (inf where missed) and the cosine of the surface normal there to
        `light`; d_light : the rays' own cosines to it (a normal is a mix of the ray and the centre)."""
        b = d @ centre
        disc = b * b - (centre @ centre - radius * radius)
        t = np.where(disc >= 0, b - np.sqrt(np.maximum(disc, 0)), np.inf)
        facing = (np.where(np.isfinite(t), t, 0.0) * d_light - centre @ light) / radius
        return t, facing

    @staticmethod
    def _hit_capsule(d: np.ndarray, d_light: np.ndarray, a: np.ndarray, b: np.ndarray, radius: float,
                     light: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Ray/capsule intersection for rays from the origin (after I. Quilez): as `_hit_sphere`."""
        ba = b - a
        oa = -a
        baba = ba @ ba
        bard = d @ ba
        baoa = ba @ oa
        rdoa = d @ oa
        oaoa = oa @ oa
        qa = baba - bard * bard
        qb = baba * rdoa - baoa * bard
        qc = baba * oaoa - baoa * baoa - radius * radius * baba
        h = qb * qb - qa * qc
        with np.errstate(divide="ignore", invalid="ignore"):
            t_side = (-qb - np.sqrt(np.maximum(h, 0))) / qa
        y = baoa + t_side * bard
        side_ok = (h >= 0) & (y > 0) & (y < baba) & (qa > 1e-12)
        # End caps: the sphere at whichever end the side hit fell beyond (about a, or about b = a + ba,
        # whose dot product with each ray is bard - rdoa).
        cap_is_a = y <= 0
        cb = np.where(cap_is_a, rdoa, rdoa - bard)
        cc = np.where(cap_is_a, oaoa, b @ b) - radius * radius
        ch = cb * cb - cc
        t_cap = np.where(ch >= 0, -cb - np.sqrt(np.maximum(ch, 0)), np.inf)
        t = np.where(side_ok, t_side, np.where(h >= 0, t_cap, np.inf))
        t = np.where(t > 0, t, np.inf)
        reach = np.where(np.isfinite(t), t, 0.0)
        # The normal runs from the axis point nearest the hit (a + s ba) out through the hit (reach d).
        s = np.clip((reach * bard + baoa) / baba, 0, 1)
        facing = (reach * d_light - a @ light - s * (ba @ light)) / radius
        return t, facing

    def render(self, actor: Actor, frame: int, rng: np.random.Generator) -> RenderedFrame:
        """Render frame `frame` of `actor`; `rng` draws the noise and specks."""
        return self.with_noise(self.render_clean(actor, frame), rng)

    def render_clean(self, actor: Actor, frame: int) -> RenderedFrame:
        """`render` before the sensor adds its noise and specks: the image (H, W, 3) float32, not yet
        rounded (it draws nothing at random, so frames can be made ahead, see `render_frames`)."""
        cam = self.camera
        style = self.style
        cw, ch = self._canvas_size
        depth = np.full((ch, cw), np.inf)
        colour = self._background.copy()  # float32, as remapped: each shade rounded as it is drawn
        owner = np.full((ch, cw), -1, np.int16)  # ball index that owns each pixel
        light = self._light_cam
        body_colour = np.asarray(style.body_bgr)

        def composite(box: tuple[int, int, int, int], t: np.ndarray, facing: np.ndarray, bgr: np.ndarray,
                      tag: int) -> None:
            x0, y0, x1, y1 = box
            z_here = depth[y0:y1, x0:x1]
            nearer = t < z_here
            z_here[nearer] = t[nearer]
            lit = style.ambient + (1 - style.ambient) * np.clip(facing[nearer], 0, 1)
            colour[y0:y1, x0:x1][nearer] = lit[:, None] * bgr
            owner[y0:y1, x0:x1][nearer] = tag

        # Body capsules and the head: dark, softly lit.
        ends_cam = cam.to_camera(actor.capsules[frame].reshape(-1, 3)).reshape(-1, 2, 3)
        boxes = self._boxes(ends_cam, actor.capsule_radii)
        for (a, b), radius, box in zip(ends_cam, actor.capsule_radii, boxes, strict=True):
            if box is None:
                continue
            d, dz, d_light = self._rays(*box)
            t, facing = self._hit_capsule(d, d_light, a, b, radius, light)
            composite(box, t * dz, facing, body_colour, -1)
        spheres_cam = cam.to_camera(actor.spheres[frame])
        boxes = self._boxes(spheres_cam[:, None], actor.sphere_radii)
        for centre, radius, box in zip(spheres_cam, actor.sphere_radii, boxes, strict=True):
            if box is None:
                continue
            d, dz, d_light = self._rays(*box)
            t, facing = self._hit_sphere(d, d_light, centre, radius, light)
            composite(box, t * dz, facing, body_colour, -1)
        # Balls: matte fabric, Lambertian.
        balls_cam = cam.to_camera(actor.balls[frame])
        full_area = np.zeros(len(balls_cam))
        boxes = self._boxes(balls_cam[:, None], np.full(len(balls_cam), BALL_RADIUS_MM))
        for j, (centre, box) in enumerate(zip(balls_cam, boxes, strict=True)):
            if box is None:
                continue
            d, dz, d_light = self._rays(*box)
            t, facing = self._hit_sphere(d, d_light, centre, BALL_RADIUS_MM, light)
            full_area[j] = np.isfinite(t).sum()
            composite(box, t * dz, facing, np.asarray(style.ball_colours[j % len(style.ball_colours)]), j)
        # Lens: canvas -> raw image; visibility counted in the raw image.
        image = cv2.remap(colour, self._map_x, self._map_y, cv2.INTER_LINEAR)
        ys, xs = np.nonzero(owner >= 0)
        tags = owner[ys, xs]
        ideal = np.stack([(xs - self._centre[0]) / self._focal[0], (ys - self._centre[1]) / self._focal[1]], -1)
        inside = cam.in_image(cam.distort_normalized(ideal))
        seen = np.bincount(tags[inside], minlength=len(balls_cam))
        visible = np.where(full_area > 0, seen / np.maximum(full_area, 1), 0.0)
        if style.blur_sigma > 0:
            image = cv2.GaussianBlur(image, (0, 0), style.blur_sigma)
        return RenderedFrame(image, cam.project(actor.balls[frame]), visible)

    def with_noise(self, clean: RenderedFrame, rng: np.random.Generator) -> RenderedFrame:
        """A frame from `render_clean` as the sensor records it: noise and specks drawn by `rng`, uint8.
        Its float image is changed in place."""
        image = clean.image
        image += self._noise.draw(rng, image.shape, self.style.noise_sigma)
        self._add_specks(image, rng)
        return replace(clean, image=_as_recorded(image))

    def _add_specks(self, image: np.ndarray, rng: np.random.Generator) -> None:
        """Small saturated dots well under the noise threshold (1 to 4 pixels)."""
        h, w = image.shape[:2]
        for _ in range(rng.poisson(self.style.specks_per_frame)):
            size = int(rng.integers(1, 3))
            x, y = int(rng.integers(0, w - size)), int(rng.integers(0, h - size))
            hue = np.asarray(self.style.ball_colours[int(rng.integers(0, len(self.style.ball_colours)))])
            image[y:y + size, x:x + size] = hue * rng.uniform(0.6, 1.0)


FRAMES_AHEAD = 3
"""Frames `render_frames` has ready ahead of the one it hands out."""


def render_frames(renderer: Renderer, actor: Actor, frames: Iterable[int], rng: np.random.Generator,
                  ) -> Iterator[RenderedFrame]:
    """renderer.render(actor, f, rng) for each frame f in turn: the same frames, sooner on two cores.

    The noiseless part of the frames ahead (`Renderer.render_clean`) is made on a second thread while
    this one adds each frame's noise: numpy and OpenCV let go of Python's lock for most of both, and
    only the noise, drawn here in order, takes from `rng`.
    """
    with ThreadPoolExecutor(1, thread_name_prefix="render") as pool:
        todo = iter(frames)
        ahead = deque(pool.submit(renderer.render_clean, actor, f) for f in islice(todo, FRAMES_AHEAD))
        while ahead:
            clean = ahead.popleft().result()
            for f in islice(todo, 1):
                ahead.append(pool.submit(renderer.render_clean, actor, f))
            yield renderer.with_noise(clean, rng)


class BoardRenderer:
    """Renders a flat printed board (a calibration target) through one camera, lens included.

    Each raw pixel's ray (through the full lens model) is intersected with the
    board's plane and the printed image is sampled there; off the board the
    black curtain shows.
    """

    def __init__(self, camera: Camera, board_image: np.ndarray, pixels_per_mm: float,
                 style: RenderStyle | None = None) -> None:
        self.camera = camera
        self.style = style or RenderStyle()
        self.pixels_per_mm = pixels_per_mm
        # The print, with a white border as a real one has (the corners need their contrast).
        border = int(round(30 * pixels_per_mm))
        self._texture = cv2.copyMakeBorder(board_image, border, border, border, border, cv2.BORDER_CONSTANT,
                                           value=255).astype(np.float32)
        self._border = border
        ideal = _ideal_grid(camera)
        rays = np.concatenate([ideal, np.ones((len(ideal), 1))], axis=1)
        self._rays_world = rays @ camera.rotation_matrix  # R^T d for every pixel, (H*W, 3)
        self._noise = _Noise()

    def render(self, rotation: np.ndarray, origin: np.ndarray, rng: np.random.Generator,
               brightness: float = 200.0) -> np.ndarray:
        """(H, W, 3) uint8 BGR frame of the board whose point (x, y) mm (x along its width, y down it)
        lies at ``origin + rotation[:, 0] * x + rotation[:, 1] * y``, world millimetres."""
        w, h = self.camera.size
        centre = self.camera.position
        normal = rotation[:, 2]
        denominator = self._rays_world @ normal
        with np.errstate(divide="ignore", invalid="ignore"):
            s = ((origin - centre) @ normal) / denominator
        hit = centre + s[:, None] * self._rays_world
        local = (hit - origin) @ rotation[:, :2]
        u = (local[:, 0] * self.pixels_per_mm + self._border).astype(np.float32)
        v = (local[:, 1] * self.pixels_per_mm + self._border).astype(np.float32)
        u[~(s > 0)] = -1
        v[~(s > 0)] = -1
        # A camera pixel integrates the print over its footprint; blur the print to about that
        # size before sampling it, or the corners alias into noise no real camera shows.
        hits = (s > 0) & (u >= 0) & (v >= 0) & (u < self._texture.shape[1]) & (v < self._texture.shape[0])
        texture = self._texture
        if hits.any():
            footprint = float(np.median(s[hits])) * self.pixels_per_mm / self.camera.matrix[0, 0]
            if footprint > 1.0:
                texture = cv2.GaussianBlur(texture, (0, 0), 0.5 * footprint)
        paper = cv2.remap(texture, u.reshape(h, w), v.reshape(h, w), cv2.INTER_LINEAR,
                          borderMode=cv2.BORDER_CONSTANT, borderValue=-1.0)
        on_board = paper >= 0
        grey = np.where(on_board, 15 + paper / 255.0 * (brightness - 15), self.style.background_bgr[0])
        image = np.repeat(grey[..., None], 3, axis=2).astype(np.float32)
        if self.style.blur_sigma > 0:
            image = cv2.GaussianBlur(image, (0, 0), self.style.blur_sigma)
        image += self._noise.draw(rng, image.shape, self.style.noise_sigma)
        return _as_recorded(image)


def board_poses(camera: Camera, width_mm: float, height_mm: float, count: int, rng: np.random.Generator,
                distance_mm: tuple[float, float] = (800.0, 2000.0)):
    """Poses (rotation, origin) of a board held in front of `camera` as an operator would:
    `distance_mm` away, its centre over the whole image, tilted up to 45 degrees and turned."""
    from chromocap.core.camera import rodrigues_to_matrix

    w, h = camera.size
    for _ in range(count):
        target = rng.uniform([0.1 * w, 0.1 * h], [0.9 * w, 0.9 * h])
        ray = np.append(camera.undistort_points(target[None])[0], 1.0)
        centre_cam = ray * rng.uniform(*distance_mm) / np.linalg.norm(ray)
        tilt = rodrigues_to_matrix(rng.uniform([-0.8, -0.8, -0.35], [0.8, 0.8, 0.35]))
        origin_cam = centre_cam - tilt[:, 0] * width_mm / 2 - tilt[:, 1] * height_mm / 2
        r = camera.rotation_matrix
        yield r.T @ tilt, r.T @ (origin_cam - camera.translation)


def wand_path(frames: int, length_mm: float, centre_mm: tuple[float, float, float] = (0.0, 0.0, 1050.0),
              reach_mm: tuple[float, float, float] = (900.0, 800.0, 650.0)) -> np.ndarray:
    """(F, 2, 3) ball centres of a wand waved through the capture volume, turning every way, mm."""
    t = np.arange(frames) / 30.0
    centre = np.stack([centre_mm[0] + reach_mm[0] * np.sin(0.31 * t * 2 * np.pi + 0.3),
                       centre_mm[1] + reach_mm[1] * np.sin(0.23 * t * 2 * np.pi + 1.1),
                       centre_mm[2] + reach_mm[2] * np.sin(0.17 * t * 2 * np.pi)], -1)
    yaw, pitch = 2 * np.pi * 0.13 * t, 1.2 * np.sin(2 * np.pi * 0.19 * t)
    direction = np.stack([np.cos(pitch) * np.cos(yaw), np.cos(pitch) * np.sin(yaw), np.sin(pitch)], -1)
    return np.stack([centre - length_mm / 2 * direction, centre + length_mm / 2 * direction], axis=1)


def ball_prop(balls: np.ndarray) -> Actor:
    """An 'actor' that is only balls (a wand, an L-frame): (F, B, 3) centres, no body."""
    frames = balls.shape[0]
    return Actor(balls, np.zeros((frames, 0, 2, 3)), np.zeros(0), np.zeros((frames, 0, 3)), np.zeros(0))
