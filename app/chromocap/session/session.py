"""session.toml: the cameras' videos and offsets, the marker colours, detection settings."""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from chromocap.core.camera import Camera
from chromocap.core.colour import DetectionSettings
from chromocap.core.corrections import LabelCorrection
from chromocap.core.skeleton import BONES, COLOURS, JOINTS, colour_name
from chromocap.errors import SessionError
from chromocap.session.calibration import load_calibration
from chromocap.session.files import backup_and_write, dumps_toml, read_toml, write_text_atomic

SESSION_FILE = "session.toml"

MAX_JOINTS_PER_COLOUR = 2
"""Joint naming tries every way of giving a colour's blobs to its joints; the
thesis' scheme puts each colour on one arm and one leg joint."""

DEFAULT_BALL_DIAMETER_MM = 50.0

KNOWN_KEYS: dict[str, tuple[str, ...]] = {
    "": ("session", "cameras", "markers", "detection", "corrections", "calibration"),
    "session": ("name", "fps", "calibration"),
    "cameras": ("name", "video", "offset"),
    "detection": ("min_chroma", "min_value", "min_area"),
    "corrections": ("camera", "first", "last", "joint", "action", "with"),
    "calibration": ("board", "wand", "floor", "balls"),
    "calibration.board": ("type", "squares", "square_mm", "marker_mm", "dictionary"),
    "calibration.wand": ("colours", "length_mm"),
    "calibration.floor": ("origin", "x_axis", "y_axis"),
    "calibration.balls": ("diameter_mm",),
}
"""The keys each table of session.toml may hold (SPEC 4 and 5); a typo is an error, not a default."""


@dataclass(frozen=True)
class CameraEntry:
    """One `[[cameras]]` table: calibration name, video path (relative to the
    session folder) and the video frame shown at session frame 0."""

    name: str
    video: str
    offset: int = 0


@dataclass(frozen=True)
class Session:
    """A capture session as described by its session.toml.

    markers : joint name -> colour name, every joint of `skeleton.JOINTS` once.
    """

    folder: Path
    name: str
    fps: float
    calibration: str
    cameras: tuple[CameraEntry, ...]
    markers: dict[str, str] = field(default_factory=dict)
    detection: DetectionSettings = field(default_factory=DetectionSettings)
    corrections: tuple[LabelCorrection, ...] = ()
    rig_calibration: dict[str, Any] = field(default_factory=dict)
    """The `[calibration.*]` tables (SPEC 5) as written, kept so that saving never drops them."""

    @property
    def ball_diameter_mm(self) -> float:
        """The balls' diameter, `[calibration.balls] diameter_mm` (checked on loading)."""
        return float(self.rig_calibration.get("balls", {}).get("diameter_mm", DEFAULT_BALL_DIAMETER_MM))

    @property
    def path(self) -> Path:
        """The session.toml file."""
        return self.folder / SESSION_FILE

    @property
    def calibration_path(self) -> Path:
        return self.folder / self.calibration

    def video_path(self, index: int) -> Path:
        """Absolute path of camera `index`'s video."""
        return self.folder / self.cameras[index].video

    @property
    def offsets(self) -> tuple[int, ...]:
        return tuple(c.offset for c in self.cameras)

    def with_offsets(self, offsets: list[int] | tuple[int, ...]) -> Session:
        """A copy with new camera offsets (same order as `cameras`)."""
        if len(offsets) != len(self.cameras):
            raise ValueError("one offset per camera")
        cameras = tuple(replace(c, offset=int(o)) for c, o in zip(self.cameras, offsets, strict=True))
        return replace(self, cameras=cameras)

    def marker_warnings(self) -> tuple[str, ...]:
        """What `[markers]` asks that no footage can answer: a limb's last joint (a wrist, an ankle) on the
        colour of the joint before it. Only their segment joins them, and it keeps its length whichever way
        the two balls are named; on a limb held folded, the next segment (upper arm, thigh) does too."""
        ends = [j for j in JOINTS if sum(j in bone for bone in BONES) == 1]
        pairs = [f"{a} and {b} ({self.markers[a]})" for a, b in BONES
                 if b in ends and self.markers[a] == self.markers[b]]
        if not pairs:
            return ()
        return (f"[markers] puts {', '.join(pairs)} on one colour: on a limb held folded the two can be named the "
                "wrong way round; give each the colour of a joint on another limb",)

    def colour_joints(self) -> dict[int, tuple[int, ...]]:
        """Colour class id (1..6) -> indices of the joints wearing that colour."""
        out: dict[int, list[int]] = {}
        for j, joint in enumerate(JOINTS):
            out.setdefault(COLOURS.index(self.markers[joint]) + 1, []).append(j)
        return {k: tuple(v) for k, v in out.items()}

    def load_cameras(self) -> list[Camera]:
        """The calibrated cameras of this session, in `cameras` order.

        Raises SessionError when calibration.toml lacks a camera named here.
        """
        calibrated = {cam.name: cam for cam in load_calibration(self.calibration_path)}
        missing = [c.name for c in self.cameras if c.name not in calibrated]
        if missing:
            raise SessionError(
                f"camera {', '.join(repr(m) for m in missing)} is not in {self.calibration}", self.path
            )
        return [calibrated[c.name] for c in self.cameras]

    def to_toml(self) -> str:
        """session.toml text."""
        data: dict[str, Any] = {
            "session": {"name": self.name, "fps": float(self.fps), "calibration": self.calibration},
            "cameras": [{"name": c.name, "video": c.video, "offset": int(c.offset)} for c in self.cameras],
            "markers": {j: self.markers[j] for j in JOINTS},
            "detection": {
                "min_chroma": int(self.detection.min_chroma),
                "min_value": int(self.detection.min_value),
                "min_area": float(self.detection.min_area),
            },
        }
        if self.rig_calibration:
            data["calibration"] = self.rig_calibration
        if self.corrections:
            data["corrections"] = [
                {k: v for k, v in (("camera", c.camera), ("first", c.first), ("last", c.last), ("joint", c.joint),
                                   ("action", c.action), ("with", c.other)) if v is not None}
                for c in self.corrections
            ]
        return dumps_toml(data, comments={
            "markers": "joint -> ball colour (red yellow green cyan blue magenta)",
            "detection": "colour gates; min_area in pixels at 640x480, scaled with image area",
            "corrections": "label corrections made in the review application, applied in this order",
        })

    def save(self, backup: bool = False) -> Path | None:
        """Write session.toml atomically; with `backup`, keep the previous file first."""
        if backup:
            return backup_and_write(self.path, lambda p: write_text_atomic(p, self.to_toml()))
        write_text_atomic(self.path, self.to_toml())
        return None


def _require(table: dict[str, Any], key: str, kind: type | tuple[type, ...], where: str, path: Path) -> Any:
    if key not in table:
        raise SessionError(f"{where} has no {key!r}", path)
    value = table[key]
    if not isinstance(value, kind) or isinstance(value, bool):
        raise SessionError(f"{where} {key} has the wrong type ({type(value).__name__})", path)
    return value


def _nearest(key: str, valid: tuple[str, ...] | list[str]) -> str:
    import difflib  # only for a mistyped key (loading it would delay every start)

    close = difflib.get_close_matches(key, valid, n=1, cutoff=0.0) or difflib.get_close_matches(
        key.lower(), [v.lower() for v in valid], n=1, cutoff=0.0)
    return close[0] if close else valid[0]


def check_known_keys(data: dict[str, Any], path: Path) -> None:
    """Raise SessionError naming the first key session.toml does not know, and the nearest one it does."""

    def check(table: dict[str, Any], name: str, where: str) -> None:
        valid = KNOWN_KEYS[name]
        for key, value in table.items():
            if key not in valid:
                raise SessionError(
                    f"unknown key {key!r} in {where} (did you mean {_nearest(key, valid)!r}?)", path)
            child = f"{name}.{key}" if name else key
            if child in KNOWN_KEYS and isinstance(value, dict):
                check(value, child, f"[{child}]")
            elif child in KNOWN_KEYS and isinstance(value, list):
                for i, item in enumerate(value, start=1):
                    if isinstance(item, dict):
                        check(item, child, f"[[{child}]] #{i}")

    check(data, "", "the top level")


def _markers(table: Any, path: Path) -> dict[str, str]:
    if not isinstance(table, dict):
        raise SessionError("[markers] is missing: it names the colour of every joint", path)
    unknown = [k for k in table if k.upper() not in JOINTS]
    if unknown:
        raise SessionError(f"[markers] names unknown joint {unknown[0]!r} "
                           f"(did you mean {_nearest(unknown[0].upper(), JOINTS)!r}?)", path)
    upper: dict[str, Any] = {}
    for key, value in table.items():
        if key.upper() in upper:
            raise SessionError(f"[markers] names joint {key.upper()} twice", path)
        upper[key.upper()] = value
    missing = [j for j in JOINTS if j not in upper]
    if missing:
        raise SessionError(f"[markers] lacks joint {', '.join(missing)}", path)
    markers = {}
    for joint in JOINTS:
        value = upper[joint]
        if not isinstance(value, str):
            raise SessionError(f"[markers] {joint} must be a colour name", path)
        try:
            markers[joint] = colour_name(value)
        except ValueError as exc:
            raise SessionError(f"[markers] {joint}: {exc}", path) from None
    check_colour_counts(markers, path)
    return markers


def check_colour_counts(markers: dict[str, str], path: Path) -> None:
    """Raise SessionError when more than `MAX_JOINTS_PER_COLOUR` joints wear one colour."""
    for colour in COLOURS:
        wearing = [j for j in JOINTS if markers[j] == colour]
        if len(wearing) > MAX_JOINTS_PER_COLOUR:
            unused = [c for c in COLOURS if c not in markers.values()]
            hint = f"; {', '.join(unused)} {'is' if len(unused) == 1 else 'are'} unused" if unused else ""
            raise SessionError(
                f"[markers] puts {len(wearing)} joints on {colour} ({' '.join(wearing)}); at most "
                f"{MAX_JOINTS_PER_COLOUR} joints may share a colour{hint}", path)


def _calibration_tables(table: Any, path: Path) -> dict[str, Any]:
    if not isinstance(table, dict) or not all(isinstance(v, dict) for v in table.values()):
        raise SessionError("[calibration] must hold the tables board, wand, floor and balls", path)
    diameter = table.get("balls", {}).get("diameter_mm", DEFAULT_BALL_DIAMETER_MM)
    if isinstance(diameter, bool) or not isinstance(diameter, (int, float)) or not 0 < diameter < 1000:
        raise SessionError(f"[calibration.balls] diameter_mm must be a length in millimetres, not {diameter!r}", path)
    return table


def session_from_toml(data: dict[str, Any], folder: Path, path: Path) -> Session:
    """Build a Session from parsed session.toml data; SessionError on any problem."""
    check_known_keys(data, path)
    head = data.get("session")
    if not isinstance(head, dict):
        raise SessionError("no [session] table", path)
    fps = _require(head, "fps", (int, float), "[session]", path)
    if fps <= 0:
        raise SessionError("[session] fps must be positive", path)
    cameras_data = data.get("cameras")
    if not isinstance(cameras_data, list) or not cameras_data:
        raise SessionError("no [[cameras]] tables", path)
    cameras = []
    for i, cam in enumerate(cameras_data, start=1):
        where = f"[[cameras]] #{i}"
        if not isinstance(cam, dict):
            raise SessionError(f"{where} is not a table", path)
        offset = _require(cam, "offset", int, where, path) if "offset" in cam else 0
        cameras.append(CameraEntry(
            _require(cam, "name", str, where, path), _require(cam, "video", str, where, path), offset,
        ))
    if len(cameras) < 2:
        raise SessionError("at least two cameras are needed to triangulate", path)
    names = [c.name for c in cameras]
    if len(set(names)) != len(names):
        raise SessionError("two [[cameras]] share a name", path)
    detection_data = data.get("detection", {})
    if not isinstance(detection_data, dict):
        raise SessionError("[detection] is not a table", path)
    defaults = DetectionSettings()
    try:
        detection = DetectionSettings(
            int(detection_data.get("min_chroma", defaults.min_chroma)),
            int(detection_data.get("min_value", defaults.min_value)),
            float(detection_data.get("min_area", defaults.min_area)),
        )
    except (TypeError, ValueError):
        raise SessionError("[detection] values must be numbers", path) from None
    corrections = []
    for i, table in enumerate(data.get("corrections", []), start=1):
        where = f"[[corrections]] #{i}"
        if not isinstance(table, dict):
            raise SessionError(f"{where} is not a table", path)
        try:
            corrections.append(LabelCorrection(
                _require(table, "camera", str, where, path), _require(table, "first", int, where, path),
                _require(table, "last", int, where, path), _require(table, "joint", str, where, path).upper(),
                _require(table, "action", str, where, path),
                str(table["with"]).upper() if "with" in table else None,
            ))
        except ValueError as exc:
            raise SessionError(f"{where}: {exc}", path) from None
    return Session(
        folder=folder,
        name=str(head.get("name", folder.name)),
        fps=float(fps),
        calibration=str(head.get("calibration", "calibration.toml")),
        cameras=tuple(cameras),
        markers=_markers(data.get("markers"), path),
        detection=detection,
        corrections=tuple(corrections),
        rig_calibration=_calibration_tables(data.get("calibration", {}), path),
    )


def load_session(location: str | Path) -> Session:
    """Read a session from its folder or its session.toml file."""
    location = Path(location)
    path = location / SESSION_FILE if location.is_dir() else location
    if not path.exists():
        where = location if location.exists() else path
        raise SessionError("no session here (session.toml not found)", where)
    return session_from_toml(read_toml(path, SessionError), path.parent, path)


def default_markers() -> dict[str, str]:
    """The demo's colour assignment: each colour on one arm joint and the
    leg joint below it (shoulder/hip, elbow/knee, wrist/ankle)."""
    arm = ("LSHO", "LELB", "LWRI", "RSHO", "RELB", "RWRI")
    leg = ("LHIP", "LKNE", "LANK", "RHIP", "RKNE", "RANK")
    out = {}
    for colour, a, b in zip(COLOURS, arm, leg, strict=True):
        out[a] = colour
        out[b] = colour
    return out
