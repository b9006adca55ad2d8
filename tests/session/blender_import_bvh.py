"""Run by Blender: import a BVH with Blender's own importer, print bone head positions (world, metres) as JSON."""
import builtins
import json
import sys

_open = builtins.open


def open_without_u(file, mode="r", *args, **kwargs):  # Blender's importer asks for 'rU', which Python 3.11 rejects
    return _open(file, mode.replace("U", ""), *args, **kwargs)


builtins.open = open_without_u
import bpy  # noqa: E402

bvh, out = sys.argv[sys.argv.index("--") + 1:][:2]
bpy.ops.import_anim.bvh(filepath=bvh, global_scale=1.0, frame_start=1, use_fps_scale=False)
armature = next(o for o in bpy.context.scene.objects if o.type == "ARMATURE")
scene = bpy.context.scene
result = {"frames": [], "bones": [b.name for b in armature.pose.bones]}
start, end = int(armature.animation_data.action.frame_range[0]), int(armature.animation_data.action.frame_range[1])
for frame in range(start, end + 1):
    scene.frame_set(frame)
    result["frames"].append({b.name: list(armature.matrix_world @ b.head) for b in armature.pose.bones})
with _open(out, "w") as handle:
    json.dump(result, handle)
