"""Measures a written stream in Blender (3.4, headless): imports the original take and the
stream with Blender's own BVH importer, plays both, and prints the largest frame-to-frame change
of the stream's bones (root mean square over the bones of their heads relative to the hips) over the 99th percentile of the same in the take.

    blender -b -P scripts/blender_check.py -- ORIGINAL.bvh STREAM.bvh [ORIGINAL STREAM ...]
"""

import builtins
import math
import sys

import bpy

# Blender 3.4's BVH importer opens files with mode 'rU', which Python 3.11 no longer accepts.
_open = builtins.open


def _open_without_u(file, mode="r", *args, **kwargs):
    return _open(file, mode.replace("U", ""), *args, **kwargs)


builtins.open = _open_without_u


def steps_of(path):
    bpy.ops.object.select_all(action="DESELECT")
    bpy.ops.import_anim.bvh(filepath=path, update_scene_fps=True, update_scene_duration=True)
    arm = bpy.context.selected_objects[0]
    action = arm.animation_data.action
    first, last = (int(round(v)) for v in action.frame_range)
    # The hips (the travel may ride on a joint above them in the original and on the hips in
    # the loop), else the first bone.
    hips = [b for b in arm.pose.bones if b.name.split(":")[-1].lower() in ("hips", "hip", "pelvis")]
    root = hips[0] if hips else arm.pose.bones[0]
    bones = [b for b in arm.pose.bones if b != root]
    frames = []
    for f in range(first, last + 1):
        bpy.context.scene.frame_set(f)
        origin = arm.matrix_world @ root.head
        frames.append([(arm.matrix_world @ b.head) - origin for b in bones])
    bpy.data.objects.remove(arm)
    steps = []
    for a, b in zip(frames, frames[1:]):
        steps.append(math.sqrt(sum((y - x).length_squared for x, y in zip(a, b)) / len(a)))
    return steps


def percentile(values, p):
    v = sorted(values)
    pos = p * (len(v) - 1)
    lo = int(pos)
    hi = min(lo + 1, len(v) - 1)
    return v[lo] + (v[hi] - v[lo]) * (pos - lo)


args = sys.argv[sys.argv.index("--") + 1:]
for original, stream in zip(args[::2], args[1::2]):
    p99 = percentile(steps_of(original), 0.99)
    pop = max(steps_of(stream)) / max(p99, 1e-12)
    print(f"BLENDER {original}: stream pop {pop:.2f}")
