#!/usr/bin/env bash
# Starts the editor in a real window under Xvfb on a clip and writes a screenshot.
# Usage: scripts/screenshot.sh CLIP OUT.png [SECONDS]
# Needs xvfb and imagemagick (apt-get install -y xvfb imagemagick mesa-vulkan-drivers).
set -euo pipefail
clip=${1:?usage: scripts/screenshot.sh CLIP OUT.png [SECONDS]}
out=${2:?usage: scripts/screenshot.sh CLIP OUT.png [SECONDS]}
wait_secs=${3:-8}
cd "$(dirname "$0")/.."
cargo build --release --quiet
display=:$(( (RANDOM % 400) + 100 ))
Xvfb "$display" -screen 0 1400x900x24 -nolisten tcp >/dev/null 2>&1 &
xvfb=$!
trap 'kill $app $xvfb 2>/dev/null || true' EXIT
sleep 1
DISPLAY=$display WINIT_UNIX_BACKEND=x11 ./target/release/cyclify "$clip" &
app=$!
sleep "$wait_secs"
kill -0 "$app" 2>/dev/null || { echo "the editor exited early" >&2; exit 1; }
DISPLAY=$display import -window root "$out"
echo "wrote $out"
