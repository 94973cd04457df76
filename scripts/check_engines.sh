#!/usr/bin/env bash
# Checks that glTF loops cyclify writes open and play in other engines as meant.
#
# 1. Import: Blender 3.4's glTF importer (headless) and three.js's GLTFLoader (under node) read
#    each loop; their joint positions on every key are compared with cyclify's own reading, with
#    the loop conventions (joint names, closing key at L / fps, in place) (engines/compare.py).
# 2. Repetition: each loop is played several times in a row in Godot 3 (godot3-server: headless
#    import, then engines/godot/play.gd on its AnimationPlayer), three.js (engines/three_play.mjs)
#    and Blender (engines/blender_play.py); the per-frame world positions of the hips are written
#    as CSV (target/engine-check/FILE.ENGINE.csv) and checked (engines/check_repeats.py): an
#    in-place loop comes back to the same place every repetition; a travelling loop whose root
#    motion the engine carries on (Godot's AnimationTree root motion, three.js with the root
#    track accumulated, Blender's Cycles "repeat with offset") moves one loop delta per
#    repetition, the one cyclify wrote.
#
# Every engine must run: a missing engine, an engine that fails or writes nothing fails the
# check. Needs blender, npm/node, godot3-server and python3-numpy (apt-get install blender npm
# godot3-server python3-numpy); three.js is installed into target/engine-check.
#   scripts/check_engines.sh [--loops N] [--root-forms]
# --root-forms also writes and checks the root forms for engines: `--root motion` (a root joint
# `root` added above the hips, or CYCLIFY_ROOT_JOINT) and `--root in-place --face +z` of the
# CMU walk, and `--root in-place` and `--root motion` of a capture that turns 96 degrees a loop
# (Bandai's walk turning left, whose reference joint joint_Root carries the root motion). Each
# is played several times; the in-place loops' seams are compared with the root-motion loops'
# as Godot and three.js carry them on (engines/check_seams.py). This script is run by hand
# (it takes minutes and three engines); CI runs the Rust tests of the same forms
# (tests/root_forms.rs).
set -euo pipefail
cd "$(dirname "$0")/.."
loops=3
root_forms=0
while [ $# -gt 0 ]; do
  case "$1" in
    --loops) loops=$2; shift 2 ;;
    --root-forms) root_forms=1; shift ;;
    *) echo "usage: scripts/check_engines.sh [--loops N] [--root-forms]" >&2; exit 2 ;;
  esac
done
clips=${CYCLIFY_CLIPS:-../shared/clips}
root_joint=${CYCLIFY_ROOT_JOINT:-root}
out=target/engine-check
missing=()
command -v blender >/dev/null || missing+=(blender)
command -v node >/dev/null || missing+=(nodejs)
command -v npm >/dev/null || missing+=(npm)
command -v godot3-server >/dev/null || missing+=(godot3-server)
python3 -c 'import sys' 2>/dev/null || missing+=(python3)
if [ ${#missing[@]} -gt 0 ]; then
  echo "check_engines: not installed: ${missing[*]} (apt-get install ${missing[*]} python3-numpy)" >&2
  exit 1
fi
mkdir -p "$out"
rm -f "$out"/*.ours.json "$out"/*.blender.json "$out"/*.three.json "$out"/*.csv "$out"/*.log
cargo build --release --no-default-features --bin cyclify --example joint_positions
bin=target/release/cyclify
walk=$clips/cmu-bvh11/131_01.bvh
"$bin" loop "$walk" -o "$out/walk.glb"
"$bin" loop "$walk" -o "$out/walk_inplace.glb" --root in-place
"$bin" loop "$clips/gltf/cmu-131_03.glb" -o "$out/hop_from_gltf.glb"
"$bin" loop "$clips/fbx/bandai-dataset-2_walk_normal_001.fbx" -o "$out/walk_from_fbx.glb"
"$bin" loop "$clips/animation-toolkit/mixamo/walking.bvh" -o "$out/mixamo_inplace.glb" --root in-place
files=("$out/walk.glb" "$out/walk_inplace.glb" "$out/hop_from_gltf.glb" "$out/walk_from_fbx.glb" "$out/mixamo_inplace.glb")
# What each file's repetition check plays: file, hips joint, the joint whose motion an engine
# carries on (- for none), and the check per engine (Godot, three.js, Blender; see
# engines/check_repeats.py): a travelling loop wraps back in Godot and three.js and walks on in
# Blender (its location curves repeat with offset; Godot's and three.js's root motion need a
# root joint that moves on the ground alone, which the hips are not).
# root_motion.glb (tests/fixtures/gltf: a robot whose root joint walks an arc, 10 degrees and
# 1.2 m per stride) checks the check: each engine must carry its known root motion.
cp tests/fixtures/gltf/root_motion.glb "$out/"
files+=("$out/root_motion.glb")
plays=("root_motion.glb Hips root carry carry carry-translation" "walk.glb Hips Hips wrap wrap carry-translation" "walk_inplace.glb Hips - wrap wrap wrap")
if [ "$root_forms" = 1 ]; then
  "$bin" loop "$walk" -o "$out/walk_motion.glb" --root motion \
    || { echo "check_engines: cyclify loop --root motion failed" >&2; exit 1; }
  "$bin" loop "$walk" -o "$out/walk_inplace_face.glb" --root in-place --face +z \
    || { echo "check_engines: cyclify loop --root in-place --face +z failed" >&2; exit 1; }
  turn=$clips/bandai-namco/dataset-2/dataset-2_walk-turn-left_feminine_001.bvh
  "$bin" loop "$turn" -o "$out/turn_inplace.glb" --root in-place \
    || { echo "check_engines: cyclify loop --root in-place (turning walk) failed" >&2; exit 1; }
  "$bin" loop "$turn" -o "$out/turn_motion.glb" --root motion \
    || { echo "check_engines: cyclify loop --root motion (turning walk) failed" >&2; exit 1; }
  files+=("$out/walk_motion.glb" "$out/walk_inplace_face.glb" "$out/turn_inplace.glb" "$out/turn_motion.glb")
  plays+=("walk_motion.glb Hips $root_joint carry carry carry-translation" "walk_inplace_face.glb Hips - wrap wrap wrap"
    "turn_motion.glb Hips joint_Root carry carry carry-translation" "turn_inplace.glb Hips - wrap wrap wrap")
fi
target/release/examples/joint_positions "${files[@]}"

echo "== import: Blender"
blender -b --factory-startup --python-exit-code 1 -P scripts/engines/blender_import.py -- "${files[@]}" > "$out/blender_import.log" 2>&1 \
  || { tail -20 "$out/blender_import.log"; echo "check_engines: Blender failed" >&2; exit 1; }
grep -E "^checked" "$out/blender_import.log"
echo "== import: three.js"
if [ ! -d "$out/node_modules/three" ]; then
  (cd "$out" && npm init -y >/dev/null && npm install --no-audit --no-fund three@0.187.0 >/dev/null)
fi
cp scripts/engines/three_import.mjs scripts/engines/three_play.mjs "$out/"
(cd "$out" && node three_import.mjs "${files[@]/#$out\//}")
echo "== import: compared with cyclify's reading"
python3 scripts/engines/compare.py --require blender,three "${files[@]}"

echo "== repetition: Godot 3, three.js, Blender ($loops loops each)"
proj=$out/godot
rm -rf "$proj"
cp -r scripts/engines/godot "$proj"
mkdir -p "$proj/input"
for p in "${plays[@]}"; do
  read -r f _ <<<"$p"
  cp "$out/$f" "$proj/input/"
  # Keys kept as written: the importer's animation optimizer off, sampled at the loop's rate
  # (Godot 3.2 resamples at 15 fps and simplifies tracks by default). Materials built in: a
  # headless editor that extracts them to files rescans and never quits.
  fps=$(python3 -c "import json; print(round(json.load(open('$out/$f.ours.json'))['fps']))")
  printf '[remap]\n\nimporter="scene"\n\n[params]\n\nmaterials/storage=0\nanimation/fps=%s\nanimation/optimizer/enabled=false\n' "$fps" > "$proj/input/$f.import"
done
timeout 120 godot3-server --path "$proj" -e --quit > "$out/godot_import.log" 2>&1 \
  || { tail -20 "$out/godot_import.log"; echo "check_engines: Godot's import failed or did not finish in 120 s" >&2; exit 1; }
failed=0
for p in "${plays[@]}"; do
  read -r f hips carried mode_godot mode_three mode_blender <<<"$p"
  fps=$(python3 -c "import json; print(json.load(open('$out/$f.ours.json'))['fps'])")
  bones=$hips
  [ "$carried" = - ] || [ "$carried" = "$hips" ] || bones=$hips,$carried
  gargs=(scene="res://input/$f" loops="$loops" fps="$fps" bones="$bones")
  targs=(--loops "$loops" --fps "$fps" --bones "$bones")
  bargs=(--loops "$loops" --fps "$fps" --bones "$bones")
  [ "$mode_godot" = wrap ] || gargs+=(root_motion="$carried")
  [ "$mode_three" = wrap ] || targs+=(--root-motion "$carried")
  [ "$mode_blender" = wrap ] || bargs+=(--repeat-offset "$carried")
  timeout 300 godot3-server --path "$proj" -s play.gd "${gargs[@]}" > "$out/$f.godot.csv" 2> "$out/$f.godot.log" \
    || { tail -5 "$out/$f.godot.log"; echo "check_engines: Godot failed on $f" >&2; exit 1; }
  (cd "$out" && node three_play.mjs "$f" "${targs[@]}") > "$out/$f.three.csv" \
    || { echo "check_engines: three.js failed on $f" >&2; exit 1; }
  blender -b --factory-startup --python-exit-code 1 -P scripts/engines/blender_play.py -- "$out/$f" "${bargs[@]}" > "$out/$f.blender.csv" 2> "$out/$f.blender.log" \
    || { tail -5 "$out/$f.blender.log"; echo "check_engines: Blender failed on $f" >&2; exit 1; }
  python3 scripts/engines/check_repeats.py "$out/$f" "$out/$f.godot.csv" "$mode_godot" "$hips" || failed=$((failed + 1))
  python3 scripts/engines/check_repeats.py "$out/$f" "$out/$f.three.csv" "$mode_three" "$hips" || failed=$((failed + 1))
  python3 scripts/engines/check_repeats.py "$out/$f" "$out/$f.blender.csv" "$mode_blender" "$hips" || failed=$((failed + 1))
done
if [ "$root_forms" = 1 ]; then
  echo "== seams: in place against root motion carried on (Godot 3, three.js)"
  python3 scripts/engines/check_seams.py \
    "$out/walk_inplace_face.glb.godot.csv:$out/walk_motion.glb.godot.csv" \
    "$out/walk_inplace_face.glb.three.csv:$out/walk_motion.glb.three.csv" \
    "$out/turn_inplace.glb.godot.csv:$out/turn_motion.glb.godot.csv" \
    "$out/turn_inplace.glb.three.csv:$out/turn_motion.glb.three.csv" || failed=$((failed + 1))
fi
if [ "$failed" -gt 0 ]; then
  echo "check_engines: $failed repetition checks failed" >&2
  exit 1
fi
echo "check_engines: every engine ran; all checks passed"
