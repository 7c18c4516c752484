"""Run inside Blender: import the BVH given after ``--`` with the importer's default options
(forward -Z, up Y) and print the world positions of a few bones at the first and last frame."""

import builtins
import json
import sys

import bpy

_open = builtins.open


def _open_without_u(file, mode="r", *args, **kwargs):
    # Debian's Blender 3.4 BVH add-on opens with 'rU', which Python 3.11 no longer accepts.
    return _open(file, mode.replace("U", ""), *args, **kwargs)


builtins.open = _open_without_u
path = sys.argv[sys.argv.index("--") + 1]
bpy.ops.wm.read_factory_settings(use_empty=True)
bpy.ops.import_anim.bvh(filepath=path)
arm = next(o for o in bpy.data.objects if o.type == "ARMATURE")
scene = bpy.context.scene
out = []
for frame in (scene.frame_start, scene.frame_end):
    scene.frame_set(frame)
    world = arm.matrix_world
    row = {"frame": frame}
    for name in ("Hips", "Head", "LeftUpLeg", "RightUpLeg", "LeftLeg"):
        row[name] = list(world @ arm.pose.bones[name].head)
    out.append(row)
print("RESULT", json.dumps(out))
