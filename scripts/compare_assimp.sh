#!/usr/bin/env bash
# Times `cyclify info FILE` against `assimp info FILE` (Debian assimp-utils), whole process, on
# every shared glTF / GLB / FBX fixture and every committed one under tests/fixtures/. The two
# commands run in pairs, interleaved (cyclify then assimp, then assimp then cyclify, ...), so a
# load that comes and goes on a shared machine falls on both alike; the ratio per file is the
# median over the pairs of assimp's time / cyclify's time (above 1: cyclify is faster), printed
# with the two medians, then the geometric mean of the ratios. COMPARE_WITH=hyperfine times each
# file with one hyperfine run instead (all runs of one command, then the other; means). A file
# either reader cannot read is reported, not timed, and makes the script exit non-zero.
#   scripts/compare_assimp.sh [PAIRS]          (default 20 pairs, after 3 warm-up pairs)
# Needs: apt-get install assimp-utils (and hyperfine for COMPARE_WITH=hyperfine). Builds
# cyclify (release, no default features).
set -euo pipefail
cd "$(dirname "$0")/.."
runs=${1:-20}
clips=${CYCLIFY_CLIPS:-../shared/clips}
command -v assimp >/dev/null || { echo "assimp is not installed (apt-get install assimp-utils)" >&2; exit 1; }
if [ "${COMPARE_WITH:-}" = hyperfine ] && ! command -v hyperfine >/dev/null; then
  echo "hyperfine is not installed (apt-get install hyperfine)" >&2
  exit 1
fi
cargo build --release --no-default-features --bin cyclify >&2
bin=$PWD/target/release/cyclify
out=target/compare-assimp
mkdir -p "$out"
files=()
while IFS= read -r f; do files+=("$f"); done < <(
  { ls "$clips"/gltf/*.glb "$clips"/gltf/*.gltf "$clips"/fbx/*.fbx; find tests/fixtures -name '*.glb' -o -name '*.gltf' -o -name '*.fbx'; } 2>/dev/null | sort)
[ ${#files[@]} -gt 0 ] || { echo "no fixtures found (is $clips there?)" >&2; exit 1; }

cat > "$out/pairs.py" <<'PY'
"""FILE -> cyclify median, assimp median, median of the per-pair ratios (seconds)."""
import statistics, subprocess, sys, time
bin, f, runs = sys.argv[1], sys.argv[2], int(sys.argv[3])
cmds = [[bin, "info", f], ["assimp", "info", f]]
t = [[], []]
for k in range(runs + 3):
    order = (0, 1) if k % 2 == 0 else (1, 0)
    for i in order:
        s = time.perf_counter()
        subprocess.run(cmds[i], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, check=True)
        if k >= 3:
            t[i].append(time.perf_counter() - s)
ratios = [a / c for c, a in zip(t[0], t[1])]
print(statistics.median(t[0]), statistics.median(t[1]), statistics.median(ratios))
PY

printf '%-72s %18s %8s\n' "file" "ms cyclify/assimp" "ratio"
ratios=()
failed=0
for f in "${files[@]}"; do
  ok_c=ok
  ok_a=ok
  "$bin" info "$f" >/dev/null 2>"$out/err.txt" || ok_c="FAILED ($(head -c 120 "$out/err.txt" | tr '\n' ' '))"
  assimp info "$f" >/dev/null 2>&1 || ok_a=FAILED
  if [ "$ok_c" != ok ] || [ "$ok_a" != ok ]; then
    printf '%-72s cyclify %s, assimp %s\n' "$f" "$ok_c" "$ok_a"
    failed=$((failed + 1))
    continue
  fi
  if [ "${COMPARE_WITH:-}" = hyperfine ]; then
    hyperfine -N --warmup 3 --runs "$runs" --export-json "$out/run.json" \
      "$bin info $f" "assimp info $f" >/dev/null 2>&1
    read -r tc ta r < <(python3 -c "import json; r=json.load(open('$out/run.json'))['results']; print(r[0]['mean'], r[1]['mean'], r[1]['mean'] / r[0]['mean'])")
  else
    read -r tc ta r < <(python3 "$out/pairs.py" "$bin" "$f" "$runs")
  fi
  ratio=$(python3 -c "print(f'{$r:.2f}')")
  ratios+=("$ratio")
  printf '%-72s %18s %8s\n' "$f" "$(python3 -c "print(f'{$tc * 1e3:.1f}/{$ta * 1e3:.1f}')")" "${ratio}x"
done
if [ ${#ratios[@]} -gt 0 ]; then
  python3 -c "import math, sys; r = [float(x) for x in sys.argv[1:]]; print(f'speed ratio (assimp time / cyclify time): geometric mean {math.exp(sum(map(math.log, r)) / len(r)):.2f}x, min {min(r):.2f}x, max {max(r):.2f}x over {len(r)} files')" "${ratios[@]}"
fi
[ "$failed" -eq 0 ] || { echo "$failed files could not be read by one of the two" >&2; exit 1; }
