#!/usr/bin/env bash
# An animator's journey through the editor in a real window under Xvfb, driven by xdotool, with
# a screenshot after each step: open, scrub the seam, edit events, change the method, compare
# (A/B, onion skins, trajectories, camera presets), export, quit.
# Usage: scripts/journey.sh CLIP OUTDIR [WIDTHxHEIGHT]
# Needs xvfb, xdotool and imagemagick (apt-get install -y xvfb xdotool imagemagick
# mesa-vulkan-drivers) and a release build (cargo build --release).
set -euo pipefail
usage="usage: scripts/journey.sh CLIP OUTDIR [WIDTHxHEIGHT]"
clip=${1:?$usage}
out=${2:?$usage}
size=${3:-1400x900}
width=${size%x*}
height=${size#*x}
cd "$(dirname "$0")/.."
bin=./target/release/cyclify
[ -x "$bin" ] || { echo "build first: cargo build --release" >&2; exit 1; }
mkdir -p "$out"
# The clip is copied, so that sidecars and exports land beside the copy.
work=$(mktemp -d)
cp "$clip" "$work/"
copy="$work/$(basename "$clip")"
display=:$(( (RANDOM % 400) + 100 ))
Xvfb "$display" -screen 0 "${width}x${height}x24" -nolisten tcp >/dev/null 2>&1 &
xvfb=$!
app=
trap 'kill $app $xvfb 2>/dev/null || true; rm -rf "$work"' EXIT
sleep 1
export DISPLAY=$display
runtime=$(mktemp -d)
WINIT_UNIX_BACKEND=x11 XDG_RUNTIME_DIR=$runtime HOME=$work "$bin" "$copy" 2>"$out/stderr.txt" &
app=$!
sleep 3
window=$(xdotool search --name cyclify | head -1)
xdotool windowsize "$window" "$width" "$height" windowmove "$window" 0 0
# No window manager runs: give the window the keyboard focus by hand.
xdotool windowfocus --sync "$window" 2>/dev/null || true
step=0
shot() {
  sleep "${2:-2}"
  step=$((step + 1))
  import -window root "$out/$(printf %02d "$step")-$1.png"
}
# Keys go by XTEST to the window with the focus (winit ignores synthetic key events).
key() { xdotool key --delay 120 "$@"; sleep 0.5; }
click() { xdotool mousemove "$1" "$2" click 1; sleep 0.6; }
shot opened 8
# Seam: seam mode, the first frame of its window, a few frames on.
key s
key Home
key Right Right Right Right Right
shot seam
# Events: the next event selected, nudged three frames, one added at the playhead.
key Tab
key alt+Right alt+Right alt+Right
key k
shot events 4
# Method: the list opened, then closed with Escape (the side panel's rows keep their places at
# every window size).
click 60 90
shot method-list 1
key Escape
# Compare: A/B flip (twice), onion skins, trajectories, camera presets.
key b
shot ab-corrected 2
key b
shot ab-original 2
key o
key g
key t
key 1
shot onion-trails-front 3
key 7
shot top 2
key 3
key o
shot side-overlaid 2
# Export: the dialog (it starts from the side panel's output), Enter writes the loop.
key ctrl+e
shot export 2
key Return
shot exported 2
# Quit: Ctrl+Q asks about the unsaved edits.
key ctrl+q
shot quit-asks 2
echo "screenshots in $out"
