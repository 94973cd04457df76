"""Plays a glTF's animation N times in a row in Blender 3.4 (its own glTF importer; every F-curve
given a Cycles modifier, Blender's way of repeating an action) and prints per-frame world
positions of chosen bones (glTF axes: Y up) as CSV on stdout, between BEGIN CSV and END CSV.

    blender -b --factory-startup -P scripts/engines/blender_play.py -- FILE.glb --loops 3 --fps 120 \
        --bones Hips,LeftFoot [--animation NAME] [--repeat-offset BONE]

With --repeat-offset BONE that bone's location curves repeat with offset (Cycles mode
"Repeat with Offset": each repetition starts where the last ended), the way an animator makes a
travelling cycle walk on in Blender; other curves repeat plainly.
"""

import sys

import bpy
import numpy

if "bool" not in numpy.__dict__:
    numpy.bool = bool  # Blender 3.4's glTF add-on uses the alias newer numpy removed

argv = sys.argv[sys.argv.index("--") + 1:]
path = argv[0]


def opt(name, default=None):
    return argv[argv.index(name) + 1] if name in argv else default


loops = int(opt("--loops", "3"))
fps = float(opt("--fps", "30"))
bones = opt("--bones", "Hips").split(",")
offset_bone = opt("--repeat-offset")
bpy.ops.wm.read_factory_settings(use_empty=True)
scene = bpy.context.scene
scene.render.fps = int(round(fps))
scene.render.fps_base = scene.render.fps / fps
bpy.ops.import_scene.gltf(filepath=path)
arm = next(o for o in scene.objects if o.type == "ARMATURE")
own = [a for a in bpy.data.actions if any(fc.data_path.startswith("pose.bones") for fc in a.fcurves)]
name = opt("--animation")
action = next((a for a in own if name and (a.name == name or a.name.startswith(name + "_"))), None) if name else (own[-1] if own else None)
if action is None:
    print(f"blender_play: no animation {name!r} in {path}: {[a.name for a in bpy.data.actions]}", file=sys.stderr)
    sys.exit(1)
arm.animation_data.action = action
for b in bones + ([offset_bone] if offset_bone else []):
    if arm.pose.bones.get(b) is None:
        print(f"blender_play: no bone {b} in {path}", file=sys.stderr)
        sys.exit(1)
for fc in action.fcurves:
    mod = fc.modifiers.new("CYCLES")
    offset = offset_bone and fc.data_path == f'pose.bones["{offset_bone}"].location'
    mod.mode_after = "REPEAT_OFFSET" if offset else "REPEAT"
start, end = action.frame_range
length_frames = end - start
steps = int(round(length_frames)) * loops
print(f"INFO animation={action.name} frames={start}..{end} loops={loops} fps={fps} actions={[a.name for a in own]}")
print("BEGIN CSV")
print(",".join(["step", "time"] + [f"{b}_{c}" for b in bones for c in "xyz"]))
for k in range(steps + 1):
    f = start + k
    scene.frame_set(int(f), subframe=f - int(f))
    row = [str(k), f"{k / fps:.6f}"]
    for b in bones:
        h = arm.matrix_world @ arm.pose.bones[b].head
        row += [f"{h.x:.6f}", f"{h.z:.6f}", f"{-h.y:.6f}"]
    print(",".join(row))
print("END CSV")
