#!/usr/bin/env bash
# Measures cyclify at scale with /usr/bin/time -v (wall time and peak resident memory):
#   - `report` over 10,000 files made by copying the shared clips;
#   - `loop` on one-hour 120 fps takes, walking and standing still;
#   - `convert` of the walking hour (BVH writing throughput, with its reading).
# Everything is made under ${SCALE_DIR:-/tmp/cyclify-scale} and removed at the end. Needs about
# 3 GB of free disk. Usage: scripts/scale.sh [path to the cyclify binary]
set -euo pipefail
cd "$(dirname "$0")/.."
bin=${1:-target/release/cyclify}
[ -x "$bin" ] || cargo build --release --no-default-features
clips=${CYCLIFY_CLIPS:-../shared/clips}
dir=${SCALE_DIR:-/tmp/cyclify-scale}
rm -rf "$dir"
mkdir -p "$dir/library"
trap 'rm -rf "$dir"' EXIT

measure() { # name, command...
  local name=$1
  shift
  /usr/bin/time -v "$@" >"$dir/$name.out" 2>"$dir/$name.err" || echo "($name exited $?)"
  local wall rss
  wall=$(grep "Elapsed (wall clock)" "$dir/$name.err" | awk '{print $NF}')
  rss=$(grep "Maximum resident set size" "$dir/$name.err" | awk '{print $NF}')
  printf '%-28s wall %-9s peak RSS %6d MB\n' "$name" "$wall" $((rss / 1024))
}

echo "== making 10,000 files by copying the shared clips"
mapfile -t shared < <(find "$clips" -name '*.bvh' | sort)
for i in $(seq 0 9999); do
  src=${shared[$((i % ${#shared[@]}))]}
  cp "$src" "$dir/library/$(printf '%05d' "$i")_$(basename "$src")"
done
du -sh "$dir/library"
echo "== the one-hour takes"
"$bin" loop "$clips/animation-toolkit/nikki/120_Nikki_MedWalk.bvh" -o "$dir/walk1.bvh" >/dev/null 2>&1
n=$(awk '/^Frames:/ {print $2}' "$dir/walk1.bvh")
"$bin" loop "$clips/animation-toolkit/nikki/120_Nikki_MedWalk.bvh" -o "$dir/walking_hour.bvh" \
  --repeat $(((432000 + n - 1) / n)) >/dev/null 2>&1
# Standing still: the first pose of CMU 131_01, swaying by half a millimetre, for 432,000 frames.
awk 'h == 0 { if ($1 == "Frames:") { print "Frames: 432000"; next } print; if ($1 == "Frame" && $2 == "Time:") h = 1; next }
     h == 1 { n = split($0, v, " "); for (i = 0; i < 432000; i++) { s = sprintf("%.5f", v[1] + 0.05 * sin(6.2831853 * i / 480));
              for (k = 2; k <= n; k++) s = s " " v[k]; print s }; exit }' "$clips/cmu-bvh11/131_01.bvh" >"$dir/standing_hour.bvh"
ls -l "$dir"/*_hour.bvh | awk '{printf "%s %d MB\n", $NF, $5 / 1e6}'
echo "== load average: $(cut -d' ' -f1-3 /proc/loadavg) on $(nproc) cores"
measure "report 10000 files" "$bin" report "$dir/library" --csv "$dir/report.csv"
echo "   $(grep -c . "$dir/report.csv") CSV lines; $(tail -3 "$dir/report 10000 files.out" | head -1)"
measure "loop walking hour" "$bin" loop "$dir/walking_hour.bvh" -o "$dir/out.bvh"
measure "loop standing hour" "$bin" loop "$dir/standing_hour.bvh" -o "$dir/out.bvh"
measure "convert walking hour" "$bin" convert "$dir/walking_hour.bvh" -o "$dir/out.bvh"
echo "   $(($(stat -c %s "$dir/out.bvh") / 1000000)) MB written"
echo "== load average: $(cut -d' ' -f1-3 /proc/loadavg)"
