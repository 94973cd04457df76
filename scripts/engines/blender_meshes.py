# Imports each glTF/GLB/FBX file with Blender's own importer and writes the world positions of
# its meshes' vertices, deformed by the armature, on the frames cyclify's dump names
# (OUT/NAME.ours.json), in Y-up axes, to OUT/NAME.blender.json.
# Usage: blender -b --factory-startup -P blender_meshes.py -- OUT FILE...
import bpy, json, os, sys
import numpy
if not hasattr(numpy, "bool") or numpy.__version__ >= "1.24":
    numpy.bool = bool  # Blender 3.4's glTF add-on uses the alias newer numpy removed
args = sys.argv[sys.argv.index("--") + 1:]
out, files = args[0], args[1:]
for path in files:
    name = os.path.basename(path)
    ours = json.load(open(os.path.join(out, name + ".ours.json")))
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    if path.lower().endswith(".fbx"):
        bpy.ops.import_scene.fbx(filepath=path)
    else:
        bpy.ops.import_scene.gltf(filepath=path)
    arm = next(o for o in scene.objects if o.type == 'ARMATURE')
    if path.lower().endswith(".fbx"):
        # Blender's FBX importer connects a bone whose parent's tail meets its head (Bandai's
        # Hips under the floor joint), and a connected bone ignores its location keys: the
        # walk's root motion would be lost. Disconnected, the keys play as the file has them.
        bpy.context.view_layer.objects.active = arm
        bpy.ops.object.mode_set(mode='EDIT')
        for b in arm.data.edit_bones:
            b.use_connect = False
        bpy.ops.object.mode_set(mode='OBJECT')
    action = arm.animation_data.action if arm.animation_data else None
    start = action.frame_range[0] if action else scene.frame_start
    scene_fps = scene.render.fps / scene.render.fps_base
    meshes = [o for o in scene.objects if o.type == 'MESH']
    frames = []
    for k in ours["frames"]:
        t = start + k * scene_fps / ours["fps"]
        scene.frame_set(int(t), subframe=t - int(t))
        depsgraph = bpy.context.evaluated_depsgraph_get()
        verts = []
        for o in meshes:
            ev = o.evaluated_get(depsgraph)
            m = ev.to_mesh()
            for v in m.vertices:
                p = ev.matrix_world @ v.co
                verts.append([p.x, p.z, -p.y])  # Blender Z up -> Y up
            ev.to_mesh_clear()
        frames.append(verts)
    json.dump({"frames": frames, "scene_fps": scene_fps, "start": start, "meshes": [o.name for o in meshes]},
              open(os.path.join(out, name + ".blender.json"), "w"))
    print("dumped", path, len(frames[0]), "vertices")
