"""BVH (Biovision hierarchy) from the twelve joints: a skeleton sized to the actor, rotations solved per frame.

The skeleton stands in the usual BVH rest pose (Y up, facing +Z, arms out to
the sides): Hips (root, at the hip midpoint) with the legs, a Spine to the
shoulder midpoint, Neck and Head above it, and the arms from the shoulders.
Bone lengths are the actor's median segment lengths over the take; neck,
head, hands and feet, which carry no ball, are proportioned from them.

Each segment's orientation is solved from the balls: the pelvis from the hips
and the trunk direction, the chest from the shoulders and the trunk, an
upper limb from its bone direction and the plane it bends in (elbow or knee;
when the limb is straight, the body's forward direction stands in), the lower
limb from its own direction about the same hinge axis. Spine and head follow
the shoulder and hip midpoints, as twelve balls allow.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from chromocap.core.csm import MM_PER_UNIT
from chromocap.core.skeleton import JOINT_INDEX, JOINTS
from chromocap.core.trc import Z_UP_TO_Y_UP

UNITS_PER_MM = {unit: 1.0 / mm for unit, mm in MM_PER_UNIT.items()}
STRAIGHT_LIMB_DEG = 20.0
"""Below this bend a limb's hinge axis comes partly from the body's forward direction."""

X, Y, Z = np.eye(3)


@dataclass(frozen=True)
class BvhJoint:
    """One joint of the hierarchy: its offset from the parent in the rest pose (file units)."""

    name: str
    parent: int  # index into the joint list, -1 for the root
    offset: np.ndarray
    end_site: np.ndarray | None = None  # offset of the end of a chain, if this joint ends one


@dataclass(frozen=True)
class BvhTake:
    """A solved BVH: the hierarchy, the root's positions and every joint's rotation per frame.

    positions : (F, 3) root position, file units, Y up.
    rotations : (F, J, 3, 3) each joint's rotation relative to its parent.
    """

    joints: tuple[BvhJoint, ...]
    positions: np.ndarray
    rotations: np.ndarray
    frame_time: float
    unit: str


def _unit(v: np.ndarray) -> np.ndarray:
    with np.errstate(invalid="ignore", divide="ignore"):
        return v / np.linalg.norm(v, axis=-1, keepdims=True)


def _perp(v: np.ndarray, axis: np.ndarray) -> np.ndarray:
    """The part of `v` perpendicular to the unit vectors `axis` (both (F, 3))."""
    return v - np.sum(v * axis, -1, keepdims=True) * axis


def _frame(first: np.ndarray, second: np.ndarray, rest_first: np.ndarray, rest_second: np.ndarray) -> np.ndarray:
    """(F, 3, 3) rotation taking the rest directions (first, second ⊥ first) onto the posed ones."""
    posed = np.stack([first, second, np.cross(first, second)], axis=-1)
    rest = np.stack([rest_first, rest_second, np.cross(rest_first, rest_second)], axis=-1)
    return posed @ rest.T


def _fill_gaps(joints: np.ndarray) -> np.ndarray:
    """Hold each joint's last (or first) measured position through frames where it is missing."""
    filled = joints.copy()
    for j in range(joints.shape[1]):
        seen = np.isfinite(joints[:, j]).all(axis=-1)
        if not seen.any():
            raise ValueError(f"joint {JOINTS[j]} is never measured; a BVH needs every joint")
        index = np.where(seen, np.arange(len(seen)), -1)
        index = np.maximum.accumulate(index)
        index[index < 0] = np.argmax(seen)
        filled[:, j] = joints[index, j]
    return filled


def _limb(upper: np.ndarray, middle: np.ndarray, lower: np.ndarray, fallback: np.ndarray,
          rest_bone: np.ndarray, rest_bend: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Global rotations (F, 3, 3) of the upper and lower bone of a limb (shoulder-elbow-wrist, hip-knee-ankle)."""
    bone = _unit(middle - upper)
    below = _unit(lower - middle)
    bend = _perp(below, bone)
    size = np.linalg.norm(bend, axis=-1, keepdims=True)
    weight = np.clip(size / np.sin(np.deg2rad(STRAIGHT_LIMB_DEG)), 0.0, 1.0)
    spare = _unit(_perp(fallback, bone))
    bend = _unit(weight * _unit(bend) + (1 - weight) * spare)
    bend = np.where(np.isfinite(bend).all(-1, keepdims=True), bend, spare)
    upper_rotation = _frame(bone, bend, rest_bone, rest_bend)
    hinge = np.cross(bone, bend)
    lower_bend = np.cross(hinge, below)  # the lower bone turns about the same hinge
    lower_rotation = _frame(below, lower_bend, rest_bone, np.cross(np.cross(rest_bone, rest_bend), rest_bone))
    return upper_rotation, lower_rotation


def _median_length(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.nanmedian(np.linalg.norm(a - b, axis=-1)))


def solve_bvh(joints_mm: np.ndarray, fps: float, unit: str = "m") -> BvhTake:
    """Solve a BVH take from (F, 12, 3) joints in millimetres, Chromocap's world (Z up).

    Missing joints hold their nearest measured position. `unit` is the file's
    length unit: "m" (what Blender's importer takes at scale 1), "cm" or "mm".
    ValueError when a joint is never measured.
    """
    scale = UNITS_PER_MM[unit]
    p = _fill_gaps(np.asarray(joints_mm, float)) @ Z_UP_TO_Y_UP.T * scale
    j = {name: p[:, i] for name, i in JOINT_INDEX.items()}
    hips = (j["LHIP"] + j["RHIP"]) / 2
    neck = (j["LSHO"] + j["RSHO"]) / 2
    up = _unit(neck - hips)
    pelvis_left = _unit(j["LHIP"] - j["RHIP"])  # the hip balls exactly; the trunk leans as it will
    chest_left = _unit(_perp(j["LSHO"] - j["RSHO"], up))
    pelvis = _frame(pelvis_left, _unit(_perp(up, pelvis_left)), X, Y)
    chest = _frame(chest_left, up, X, Y)
    pelvis_forward, chest_forward = np.cross(pelvis_left, up), np.cross(chest_left, up)
    trunk = _median_length(neck, hips)
    hip_half = _median_length(j["LHIP"], j["RHIP"]) / 2
    shoulder_half = _median_length(j["LSHO"], j["RSHO"]) / 2
    length = {side: {
        "thigh": _median_length(j[f"{side}HIP"], j[f"{side}KNE"]),
        "shin": _median_length(j[f"{side}KNE"], j[f"{side}ANK"]),
        "upper": _median_length(j[f"{side}SHO"], j[f"{side}ELB"]),
        "fore": _median_length(j[f"{side}ELB"], j[f"{side}WRI"]),
    } for side in "LR"}
    # A body's segments are not quite rigid (the balls sit on skin and suit): the spine bends forwards to
    # reach the shoulders, the collar bones turn towards each shoulder ball, and each limb is aimed from
    # where the skeleton puts its first joint, so that those differences do not add up along a chain.
    half_spine = 0.5 * float(np.nanpercentile(np.linalg.norm(neck - hips, axis=-1), 95))
    reach = np.clip(np.linalg.norm(neck - hips, axis=-1, keepdims=True) / (2 * half_spine), 0.0, 1.0)
    bend = np.sqrt(1 - reach**2)  # sine of half the spine's bend
    middle = hips + half_spine * (reach * up - bend * chest_forward)
    skeleton_neck = hips + 2 * half_spine * reach * up
    lower_spine = _frame(_unit(middle - hips), chest_left, Y, X)
    upper_spine = _frame(_unit(skeleton_neck - middle), chest_left, Y, X)
    collar = {side: _frame(_unit(j[f"{side}SHO"] - skeleton_neck),
                           _unit(_perp(up, _unit(j[f"{side}SHO"] - skeleton_neck))), sign * X, Y)
              for side, sign in (("L", 1.0), ("R", -1.0))}
    shoulder_half = 0.5 * (_median_length(j["LSHO"], neck) + _median_length(j["RSHO"], neck))
    start = {"LSHO": skeleton_neck + shoulder_half * (collar["L"] @ X),
             "RSHO": skeleton_neck + shoulder_half * (collar["R"] @ -X),
             "LHIP": hips + hip_half * pelvis_left, "RHIP": hips - hip_half * pelvis_left}

    def limb(first: str, middle: str, last: str, bone_length: float, fallback, rest_bone, rest_bend):
        upper_rotation, _ = _limb(start[first], j[middle], j[last], fallback, rest_bone, rest_bend)
        skeleton_middle = start[first] + bone_length * (upper_rotation @ rest_bone)
        _, lower_rotation = _limb(start[first], skeleton_middle, j[last], fallback, rest_bone, rest_bend)
        return upper_rotation, lower_rotation

    # Knees bend backwards, elbows forwards (rest pose: legs down -Y, arms out along ±X, facing +Z).
    left_thigh, left_shin = limb("LHIP", "LKNE", "LANK", length["L"]["thigh"], -pelvis_forward, -Y, -Z)
    right_thigh, right_shin = limb("RHIP", "RKNE", "RANK", length["R"]["thigh"], -pelvis_forward, -Y, -Z)
    left_upper, left_fore = limb("LSHO", "LELB", "LWRI", length["L"]["upper"], chest_forward, X, Z)
    right_upper, right_fore = limb("RSHO", "RELB", "RWRI", length["R"]["upper"], chest_forward, -X, Z)
    zero = np.zeros(3)
    hierarchy: list[tuple[str, str | None, np.ndarray, np.ndarray | None, np.ndarray]] = [
        ("Hips", None, zero, None, pelvis),
        ("Spine", "Hips", zero, None, lower_spine),
        ("Spine1", "Spine", half_spine * Y, None, upper_spine),
        ("Neck", "Spine1", half_spine * Y, None, chest),
        ("Head", "Neck", 0.2 * trunk * Y, 0.4 * trunk * Y, chest),
    ]
    for side, sign, name in (("L", 1.0, "Left"), ("R", -1.0, "Right")):
        upper, fore = (left_upper, left_fore) if side == "L" else (right_upper, right_fore)
        thigh, shin = (left_thigh, left_shin) if side == "L" else (right_thigh, right_shin)
        size = length[side]
        hierarchy += [
            (f"{name}Shoulder", "Neck", zero, None, collar[side]),
            (f"{name}Arm", f"{name}Shoulder", sign * shoulder_half * X, None, upper),
            (f"{name}ForeArm", f"{name}Arm", sign * size["upper"] * X, None, fore),
            (f"{name}Hand", f"{name}ForeArm", sign * size["fore"] * X, sign * 0.7 * size["fore"] * X, fore),
            (f"{name}UpLeg", "Hips", sign * hip_half * X, None, thigh),
            (f"{name}Leg", f"{name}UpLeg", -size["thigh"] * Y, None, shin),
            (f"{name}Foot", f"{name}Leg", -size["shin"] * Y, size["shin"] * (0.45 * Z - 0.15 * Y), shin),
        ]
    names = [h[0] for h in hierarchy]
    order = _depth_first(hierarchy)
    joints = tuple(BvhJoint(hierarchy[i][0], order.index(names.index(hierarchy[i][1]))
                            if hierarchy[i][1] else -1, hierarchy[i][2], hierarchy[i][3]) for i in order)
    global_rotations = [hierarchy[i][4] for i in order]
    local = np.stack([global_rotations[k] if joint.parent < 0 else
                      np.swapaxes(global_rotations[joint.parent], -1, -2) @ global_rotations[k]
                      for k, joint in enumerate(joints)], axis=1)
    return BvhTake(joints, hips, local, 1.0 / fps, unit)


def _depth_first(hierarchy: list) -> list[int]:
    """Indices of `hierarchy` in the order a BVH file lists them (each joint before its children)."""
    children: dict[str | None, list[int]] = {}
    for i, entry in enumerate(hierarchy):
        children.setdefault(entry[1], []).append(i)
    order: list[int] = []

    def visit(i: int) -> None:
        order.append(i)
        for child in children.get(hierarchy[i][0], []):
            visit(child)

    visit(children[None][0])
    return order


def euler_zxy_deg(rotations: np.ndarray) -> np.ndarray:
    """(..., 3, 3) rotations -> (..., 3) Z, X, Y angles in degrees (BVH's `Zrotation Xrotation Yrotation`:
    R = Rz Rx Ry), unwrapped along the first axis so that angles do not jump by 360."""
    shape = rotations.shape[:-2]
    angles = Rotation.from_matrix(rotations.reshape(-1, 3, 3)).as_euler("ZXY", degrees=True).reshape(*shape, 3)
    return np.rad2deg(np.unwrap(np.deg2rad(angles), axis=0))


def format_bvh(take: BvhTake) -> str:
    """BVH text: HIERARCHY with OFFSETs and CHANNELS (root: position and ZXY rotation; others: ZXY), MOTION."""
    lines: list[str] = ["HIERARCHY"]
    children: dict[int, list[int]] = {}
    for k, joint in enumerate(take.joints):
        children.setdefault(joint.parent, []).append(k)

    def number(values: np.ndarray) -> str:
        return " ".join(f"{v:.6f}" for v in values)

    def write(k: int, depth: int) -> None:
        joint, pad = take.joints[k], "\t" * depth
        lines.append(f"{pad}{'ROOT' if joint.parent < 0 else 'JOINT'} {joint.name}")
        lines.append(f"{pad}{{")
        lines.append(f"{pad}\tOFFSET {number(joint.offset)}")
        if joint.parent < 0:
            lines.append(f"{pad}\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation")
        else:
            lines.append(f"{pad}\tCHANNELS 3 Zrotation Xrotation Yrotation")
        for child in children.get(k, []):
            write(child, depth + 1)
        if joint.end_site is not None:
            lines.extend([f"{pad}\tEnd Site", f"{pad}\t{{", f"{pad}\t\tOFFSET {number(joint.end_site)}",
                          f"{pad}\t}}"])
        lines.append(f"{pad}}}")

    write(children[-1][0], 0)
    angles = euler_zxy_deg(take.rotations)  # (F, J, 3)
    lines += ["MOTION", f"Frames: {len(take.positions)}", f"Frame Time: {take.frame_time:.8f}"]
    for position, frame_angles in zip(take.positions, angles, strict=True):
        lines.append(" ".join(f"{v:.5f}" for v in np.concatenate([position, frame_angles.ravel()])))
    return "\n".join(lines) + "\n"
