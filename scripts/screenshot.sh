#!/usr/bin/env bash
# Starts the editor in a real window under Xvfb on a clip and writes a screenshot.
# Usage: scripts/screenshot.sh CLIP OUT.png [SECONDS] [WIDTHxHEIGHT]
# Needs xvfb, xdotool and imagemagick (apt-get install -y xvfb xdotool imagemagick
# mesa-vulkan-drivers).
set -euo pipefail
usage="usage: scripts/screenshot.sh CLIP OUT.png [SECONDS] [WIDTHxHEIGHT]"
clip=${1:?$usage}
out=${2:?$usage}
wait_secs=${3:-8}
size=${4:-1400x900}
width=${size%x*}
height=${size#*x}
cd "$(dirname "$0")/.."
cargo build --release --quiet
display=:$(( (RANDOM % 400) + 100 ))
Xvfb "$display" -screen 0 "${width}x${height}x24" -nolisten tcp >/dev/null 2>&1 &
xvfb=$!
app=
trap 'kill $app $xvfb 2>/dev/null || true' EXIT
sleep 1
runtime=$(mktemp -d)
DISPLAY=$display WINIT_UNIX_BACKEND=x11 XDG_RUNTIME_DIR=$runtime ./target/release/cyclify "$clip" &
app=$!
sleep 2
# No window manager runs under Xvfb: size the window to the screen by hand.
if command -v xdotool >/dev/null; then
  window=$(DISPLAY=$display xdotool search --name cyclify | head -1 || true)
  [ -n "$window" ] && DISPLAY=$display xdotool windowsize "$window" "$width" "$height" windowmove "$window" 0 0
fi
sleep "$wait_secs"
kill -0 "$app" 2>/dev/null || { echo "the editor exited early" >&2; exit 1; }
DISPLAY=$display import -window root "$out"
echo "wrote $out"
