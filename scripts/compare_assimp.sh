#!/usr/bin/env bash
# Times `cyclify info FILE` against `assimp info FILE` (Debian assimp-utils), whole process, on
# every shared glTF / GLB / FBX fixture and every committed one under tests/fixtures/, the two
# commands paired in one hyperfine run per file (hyperfine from apt; without it, interleaved
# runs timed here). Prints per file the two mean times and the speed ratio
# assimp time / cyclify time (above 1: cyclify is faster), and the geometric mean of the ratios.
# Also prints, per file, whether each command succeeded: a reader that fails is not timed.
#   scripts/compare_assimp.sh [RUNS]          (default 20 runs each, after 3 warm-up runs)
# Needs: apt-get install assimp-utils hyperfine. Builds cyclify (release, no default features).
set -euo pipefail
cd "$(dirname "$0")/.."
runs=${1:-20}
clips=${CYCLIFY_CLIPS:-../shared/clips}
command -v assimp >/dev/null || { echo "assimp is not installed (apt-get install assimp-utils)" >&2; exit 1; }
cargo build --release --no-default-features --bin cyclify >&2
bin=$PWD/target/release/cyclify
out=target/compare-assimp
mkdir -p "$out"
files=()
while IFS= read -r f; do files+=("$f"); done < <(
  { ls "$clips"/gltf/*.glb "$clips"/gltf/*.gltf "$clips"/fbx/*.fbx; find tests/fixtures -name '*.glb' -o -name '*.gltf' -o -name '*.fbx'; } 2>/dev/null | sort)
[ ${#files[@]} -gt 0 ] || { echo "no fixtures found (is $clips there?)" >&2; exit 1; }

time_interleaved() {  # file -> "cyclify_mean assimp_mean" in seconds, runs interleaved
  python3 - "$bin" "$1" "$runs" <<'EOF'
import subprocess, sys, time
bin, f, runs = sys.argv[1], sys.argv[2], int(sys.argv[3])
cmds = [[bin, "info", f], ["assimp", "info", f]]
t = [[], []]
for _ in range(3):
    for c in cmds:
        subprocess.run(c, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
for _ in range(runs):
    for i, c in enumerate(cmds):
        s = time.perf_counter()
        subprocess.run(c, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        t[i].append(time.perf_counter() - s)
print(sum(t[0]) / runs, sum(t[1]) / runs)
EOF
}

printf '%-62s %8s %8s %10s %8s\n' "file" "cyclify" "assimp" "ms each" "ratio"
ratios=()
failed=0
for f in "${files[@]}"; do
  ok_c=ok; ok_a=ok
  "$bin" info "$f" >/dev/null 2>"$out/err.txt" || ok_c="FAILED ($(head -c 120 "$out/err.txt" | tr '\n' ' '))"
  assimp info "$f" >/dev/null 2>&1 || ok_a=FAILED
  if [ "$ok_c" != ok ] || [ "$ok_a" != ok ]; then
    printf '%-62s cyclify %s, assimp %s\n' "$f" "$ok_c" "$ok_a"
    failed=$((failed + 1))
    continue
  fi
  if command -v hyperfine >/dev/null; then
    hyperfine -N --warmup 3 --runs "$runs" --export-json "$out/run.json" \
      "$bin info $f" "assimp info $f" >/dev/null 2>&1
    read -r tc ta < <(python3 -c "import json; r=json.load(open('$out/run.json'))['results']; print(r[0]['mean'], r[1]['mean'])")
  else
    read -r tc ta < <(time_interleaved "$f")
  fi
  ratio=$(python3 -c "print(f'{$ta / $tc:.2f}')")
  ratios+=("$ratio")
  printf '%-62s %8s %8s %10s %8s\n' "$f" ok ok "$(python3 -c "print(f'{$tc*1e3:.1f}/{$ta*1e3:.1f}')")" "${ratio}x"
done
if [ ${#ratios[@]} -gt 0 ]; then
  python3 -c "import math,sys; r=[float(x) for x in sys.argv[1:]]; print(f'speed ratio (assimp time / cyclify time): geometric mean {math.exp(sum(map(math.log,r))/len(r)):.2f}x, min {min(r):.2f}x, max {max(r):.2f}x over {len(r)} files')" "${ratios[@]}"
fi
[ "$failed" -eq 0 ] || { echo "$failed files could not be read by one of the two" >&2; exit 1; }
