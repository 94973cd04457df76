#!/usr/bin/env bash
# Measures cyclify at scale with /usr/bin/time -v (wall time and peak resident memory):
#   - `report` over 10,000 files made by copying the shared clips;
#   - `batch` over the same files: the first run, a rerun with nothing changed, a rerun after
#     ten files changed, and the load time of its page (10,000 clips) in headless Chromium;
#   - `loop` on one-hour 120 fps takes, walking and standing still;
#   - `convert` of the walking hour (BVH writing throughput, with its reading).
# Everything is made under ${SCALE_DIR:-/tmp/cyclify-scale} and removed at the end. Needs about
# 4 GB of free disk. Usage: scripts/scale.sh [path to the cyclify binary]; SCALE_ONLY=batch
# measures `report` and `batch` alone.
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
  printf '%-32s wall %-9s peak RSS %6d MB\n' "$name" "$wall" $((rss / 1024))
}
seconds() { # the wall time of a measured run, in seconds
  grep "Elapsed (wall clock)" "$dir/$1.err" | awk '{n = split($NF, p, ":"); s = 0; for (i = 1; i <= n; i++) s = s * 60 + p[i]; print s}'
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
measure "batch 10000 files" "$bin" batch "$dir/library" -o "$dir/batch" -q
sed -n 2p "$dir/batch 10000 files.out" | sed 's/^/   /'
awk -v r="$(seconds "report 10000 files")" -v b="$(seconds "batch 10000 files")" \
  'BEGIN { printf "   per clip: report %.1f ms, batch %.1f ms (batch/report %.2f)\n", 1000 * r / 10000, 1000 * b / 10000, b / r }'
measure "batch rerun, nothing changed" "$bin" batch "$dir/library" -o "$dir/batch" -q
for f in $(ls "$dir/library" | head -10); do echo >>"$dir/library/$f"; done
measure "batch rerun, 10 files changed" "$bin" batch "$dir/library" -o "$dir/batch" -q
head -1 "$dir/batch rerun, 10 files changed.out" | sed 's/^/   /'
awk -v a="$(seconds "batch 10000 files")" -v b="$(seconds "batch rerun, nothing changed")" \
  'BEGIN { printf "   a rerun with nothing changed takes %.1f%% of the first run\n", 100 * b / a }'
echo "   page: $(du -sh "$dir/batch/index.html" | cut -f1), details $(du -sh "$dir/batch/index_files" | cut -f1)"
if command -v node >/dev/null && [ -x /usr/bin/chromium ] && [ -f "$(npm root -g)/puppeteer-core/package.json" ]; then
  node scripts/page_time.mjs "$dir/batch/index.html" | sed 's/^/   /'
fi
[ "${SCALE_ONLY:-}" = batch ] && { echo "== load average: $(cut -d' ' -f1-3 /proc/loadavg)"; exit 0; }
measure "loop walking hour" "$bin" loop "$dir/walking_hour.bvh" -o "$dir/out.bvh"
measure "loop standing hour" "$bin" loop "$dir/standing_hour.bvh" -o "$dir/out.bvh"
measure "convert walking hour" "$bin" convert "$dir/walking_hour.bvh" -o "$dir/out.bvh"
echo "   $(($(stat -c %s "$dir/out.bvh") / 1000000)) MB written"
echo "== load average: $(cut -d' ' -f1-3 /proc/loadavg)"
