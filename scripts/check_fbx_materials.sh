#!/usr/bin/env bash
# Checks the materials of GLBs cyclify writes from textured FBX characters against Blender 3.4's
# own glTF import: the Mixamo-style fixtures (textures embedded, and beside the file) and
# CesiumMan.fbx, each through `loop` and `convert`. Blender must find the material with the
# FBX's base colour (tests/fixtures/facts.json), the base-colour and normal images with the
# PNGs' sha256, and the mesh with its triangles. Needs blender (apt-get install blender
# python3-numpy). Usage: scripts/check_fbx_materials.sh
set -euo pipefail
cd "$(dirname "$0")/.."
command -v blender >/dev/null || { echo "check_fbx_materials: needs blender (apt-get install blender)" >&2; exit 1; }
out=target/fbx-materials-check
mkdir -p "$out"
rm -f "$out"/*.glb "$out"/blender.log
# CYCLIFY_BIN: a cyclify binary built already (else the debug build).
bin=${CYCLIFY_BIN:-target/debug/cyclify}
[ -n "${CYCLIFY_BIN:-}" ] || cargo build --quiet --bin cyclify
files=()
for f in tests/fixtures/mixamo/mixamo_walk_embedded.fbx tests/fixtures/mixamo/mixamo_walk_separate/mixamo_walk_separate.fbx tests/fixtures/CesiumMan.fbx; do
  stem=$(basename "$f" .fbx)
  for command in loop convert; do
    # `loop` exits 3 when the loop misses the bar; the file is written either way.
    "$bin" "$command" "$f" -o "$out/${stem}_$command.glb" >/dev/null || [ $? -eq 3 ]
    files+=("$out/${stem}_$command.glb")
  done
done
blender -b --factory-startup --python-exit-code 1 -P scripts/engines/blender_materials.py -- "${files[@]}" > "$out/blender.log" 2>&1 \
  || { tail -20 "$out/blender.log"; echo "check_fbx_materials: Blender failed" >&2; exit 1; }
python3 - "$out/blender.log" <<'PY'
import json, sys
facts = json.load(open("tests/fixtures/facts.json"))
base = facts["mixamo"]["source"]["base_color"]
sha = {"Body_BaseColor.png": None, "Body_Normal.png": None}
for t in facts["mixamo"]["files"]["mixamo/mixamo_walk_embedded.fbx"]["textures"]:
    sha[t["RelativeFilename"].split("/")[-1]] = t["embedded_sha256"]
bad = 0
for line in open(sys.argv[1]):
    if not line.startswith("MATERIALS "):
        continue
    r = json.loads(line[len("MATERIALS "):])
    name = r["file"].split("/")[-1]
    mats, meshes = r["materials"], r["meshes"]
    verts = sum(m["vertices"] for m in meshes.values())
    tris = sum(m["triangles"] for m in meshes.values())
    if name.startswith("mixamo"):
        m = mats.get("Body", {})
        ok = (len(mats) == 1 and all(abs(a - b) < 1e-5 for a, b in zip(m.get("base_color", []), base))
              and m.get("base_color_image") == sha["Body_BaseColor.png"] and m.get("normal_image") == sha["Body_Normal.png"]
              and tris == 4384 and meshes.get("Body", {}).get("materials") == ["Body"])
    else:
        m = next(iter(mats.values()), {})
        ok = len(mats) == 1 and m.get("base_color_image") is not None and tris == 4672
    bad += not ok
    print(f"{'ok  ' if ok else 'FAIL'} {name}: {len(mats)} material(s) {json.dumps(mats)}; {verts} vertices, {tris} triangles")
sys.exit(1 if bad else 0)
PY
