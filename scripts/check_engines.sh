#!/usr/bin/env bash
# Checks that glTF loops cyclify writes open in other engines as meant: Blender 3.4's glTF
# importer (headless) and three.js's GLTFLoader (under node) play them and their joint
# positions are compared with cyclify's own reading, with the loop conventions (joint names,
# closing key at L / fps, in place). Needs blender (apt-get install blender) and npm; three.js
# is installed into target/engine-check. Usage: scripts/check_engines.sh
set -euo pipefail
cd "$(dirname "$0")/.."
clips=${CYCLIFY_CLIPS:-../shared/clips}
out=target/engine-check
mkdir -p "$out"
cargo build --release --no-default-features --bin cyclify --example joint_positions
bin=target/release/cyclify
"$bin" loop "$clips/cmu-bvh11/131_01.bvh" -o "$out/walk.glb"
"$bin" loop "$clips/cmu-bvh11/131_01.bvh" -o "$out/walk_inplace.glb" --root in-place
"$bin" loop "$clips/gltf/cmu-131_03.glb" -o "$out/hop_from_gltf.glb"
"$bin" loop "$clips/fbx/bandai-dataset-2_walk_normal_001.fbx" -o "$out/walk_from_fbx.glb"
"$bin" loop "$clips/animation-toolkit/mixamo/walking.bvh" -o "$out/mixamo_inplace.glb" --root in-place
files=("$out/walk.glb" "$out/walk_inplace.glb" "$out/hop_from_gltf.glb" "$out/walk_from_fbx.glb" "$out/mixamo_inplace.glb")
target/release/examples/joint_positions "${files[@]}"
if command -v blender >/dev/null; then
  blender -b --factory-startup -P scripts/engines/blender_import.py -- "${files[@]}" 2>&1 | grep -E "^checked|Error" || true
else
  echo "blender is not installed (apt-get install blender): Blender checks skipped"
fi
if [ ! -d "$out/node_modules/three" ]; then
  (cd "$out" && npm init -y >/dev/null && npm install --no-audit --no-fund three@0.187.0 >/dev/null)
fi
(cd "$out" && cp ../../scripts/engines/three_import.mjs . && node three_import.mjs "${files[@]/#$out\//}")
python3 scripts/engines/compare.py "${files[@]}"
