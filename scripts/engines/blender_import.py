# Imports each GLB with Blender's own glTF importer, plays its last animation (the loop cyclify
# added) and writes every bone head's world position per key, in glTF axes (Y up).
import bpy, json, sys
import numpy
if not hasattr(numpy, "bool") or numpy.__version__ >= "1.24":
    numpy.bool = bool  # Blender 3.4's glTF add-on uses the alias newer numpy removed
files = sys.argv[sys.argv.index("--") + 1:]
for path in files:
    bpy.ops.wm.read_factory_settings(use_empty=True)
    ours = json.load(open(path + ".ours.json"))
    scene = bpy.context.scene
    scene.render.fps = int(round(ours["fps"]))
    scene.render.fps_base = scene.render.fps / ours["fps"]
    bpy.ops.import_scene.gltf(filepath=path)
    arm = next(o for o in scene.objects if o.type == 'ARMATURE')
    # The armature's own action of that animation (Blender also makes object actions, named
    # ANIMATION_OBJECT, for animated nodes that are not bones).
    bone_actions = [a for a in bpy.data.actions if any(fc.data_path.startswith("pose.bones") for fc in a.fcurves)]
    action = next((a for a in bone_actions if a.name == ours["animation"]), None) or next(a for a in bone_actions if a.name.startswith(ours["animation"]))
    arm.animation_data.action = action
    start, end = action.frame_range
    bones = [b.name for b in arm.pose.bones]
    frames = []
    f = start
    n = len(ours["frames"])
    for k in range(n):
        scene.frame_set(int(round(start)) + k)
        row = []
        for name in ours["names"]:
            pb = arm.pose.bones.get(name)
            if pb is None:
                row.append(None)
                continue
            h = arm.matrix_world @ pb.head
            row.append([h.x, h.z, -h.y])  # Blender Z up -> glTF Y up
        frames.append(row)
    json.dump({"bones": bones, "frame_range": [start, end], "frames": frames, "actions": [a.name for a in bpy.data.actions]}, open(path + ".blender.json", "w"))
    print("checked", path, start, end, len(bones))
