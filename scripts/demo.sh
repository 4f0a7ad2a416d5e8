#!/usr/bin/env bash
# scripts/demo.sh: installs what ibvr needs, builds it, generates the demo volume, bakes it and shows
# it (ibvr-view with a display; without one, renders an orbit to PNGs and prints where they are).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root"
bash scripts/deps.sh
bash scripts/build.sh "$root/build"
out=${IBVR_DEMO_DIR:-$root/demo-out}
mkdir -p "$out"
bake=$root/build/baker/ibvr-bake
"$bake" demo-volume -o "$out/demo.nrrd"
"$bake" bake "$out/demo.nrrd" -o "$out/demo.olf"
"$bake" inspect "$out/demo.olf"
if [ -n "${DISPLAY:-}" ] && [ -x "$root/build/samples/view/ibvr-view" ]; then
  exec "$root/build/samples/view/ibvr-view" "$out/demo.olf"
fi
"$root/build/samples/render/ibvr-render" "$out/demo.olf" --views rings:1:30 --size 384x384 --over 0,0,0 -o "$out/orbit"
echo "demo: orbit of $(ls "$out/orbit"/view_*.png | wc -l) PNGs in $out/orbit"
