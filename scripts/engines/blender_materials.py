"""Reads GLBs with Blender 3.4's own glTF importer (default settings) and prints, per file, one
JSON line: each material's base-colour factor (the Principled BSDF's Base Color, or the colour
the importer multiplies the base-colour image by), the sha256 of the images linked to Base
Color and (through the Normal Map node) to Normal, and each mesh's vertex and triangle counts
as Blender holds them.

    blender -b --factory-startup -P scripts/engines/blender_materials.py -- FILE.glb [FILE.glb ...]
"""

import hashlib
import json
import sys

import bpy
import numpy

# Blender 3.4's glTF importer uses numpy.bool, which numpy 1.24 removed.
numpy.bool = bool


def image_sha(node):
    if node is None or node.type != "TEX_IMAGE" or node.image is None:
        return None
    img = node.image
    data = bytes(img.packed_file.data) if img.packed_file is not None else None
    return hashlib.sha256(data).hexdigest() if data is not None else None


def upstream(socket, kind):
    """The first node of type `kind` feeding `socket`, through any chain of nodes."""
    seen = set()
    stack = [link.from_node for link in socket.links]
    while stack:
        node = stack.pop()
        if node.name in seen:
            continue
        seen.add(node.name)
        if node.type == kind:
            return node
        for s in node.inputs:
            stack.extend(link.from_node for link in s.links)
    return None


def base_factor(bsdf):
    socket = bsdf.inputs["Base Color"]
    if not socket.is_linked:
        return list(socket.default_value)
    node = socket.links[0].from_node
    # The importer multiplies the image by the factor in a Mix node: the input not linked.
    if node.type in ("MIX", "MIX_RGB"):
        for s in node.inputs:
            if s.type == "RGBA" and not s.is_linked and s.enabled:
                return list(s.default_value)
    return [1.0, 1.0, 1.0, 1.0]


argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
for path in argv:
    bpy.ops.wm.read_factory_settings(use_empty=True)
    bpy.ops.import_scene.gltf(filepath=path)
    out = {"file": path, "materials": {}, "meshes": {}}
    for mat in bpy.data.materials:
        if not mat.use_nodes:
            continue
        bsdf = next((n for n in mat.node_tree.nodes if n.type == "BSDF_PRINCIPLED"), None)
        if bsdf is None:
            continue
        out["materials"][mat.name] = {
            "base_color": [round(c, 6) for c in base_factor(bsdf)],
            "base_color_image": image_sha(upstream(bsdf.inputs["Base Color"], "TEX_IMAGE")),
            "normal_image": image_sha(upstream(bsdf.inputs["Normal"], "TEX_IMAGE")),
            "metallic": round(bsdf.inputs["Metallic"].default_value, 6),
            "roughness": round(bsdf.inputs["Roughness"].default_value, 6),
        }
    for o in bpy.data.objects:
        if o.type == "MESH":
            me = o.data
            me.calc_loop_triangles()
            out["meshes"][o.name] = {"vertices": len(me.vertices), "triangles": len(me.loop_triangles),
                                     "materials": [m.name for m in me.materials if m]}
    print("MATERIALS " + json.dumps(out))
