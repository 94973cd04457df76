#!/usr/bin/env bash
# Checks the skinned meshes cyclify reads and writes against Blender 3.4's own import: for each
# Blender-exported glTF and FBX fixture, and for GLB loops cyclify writes (from the Bandai FBX,
# carrying its mesh; from a BVH, carrying the box body), the mesh vertices as cyclify skins them
# (what the editor draws on the GPU) are compared with Blender's armature-deformed meshes on the
# same frames. Needs blender (apt-get install blender). Usage: scripts/check_meshes.sh
set -euo pipefail
cd "$(dirname "$0")/.."
clips=${CYCLIFY_CLIPS:-../shared/clips}
out=target/mesh-check
mkdir -p "$out"
cargo build --release --no-default-features --bin cyclify --example mesh_vertices
bin=target/release/cyclify
"$bin" loop "$clips/fbx/bandai-dataset-2_walk_normal_001.fbx" -o "$out/bandai_walk_from_fbx.glb" >/dev/null
"$bin" loop "$clips/bandai-namco/dataset-2/dataset-2_walk_normal_001.bvh" -o "$out/bandai_walk_from_bvh.glb" >/dev/null
files=("$clips"/gltf/*.glb "$clips"/gltf/*.gltf "$clips"/fbx/*.fbx "$out/bandai_walk_from_fbx.glb" "$out/bandai_walk_from_bvh.glb")
target/release/examples/mesh_vertices "$out" "${files[@]}"
blender -b --factory-startup -P scripts/engines/blender_meshes.py -- "$out" "${files[@]}" 2>&1 | grep -E "^dumped|Error" || true
python3 scripts/engines/compare_meshes.py "$out" "${files[@]##*/}"
