#!/usr/bin/env bash
# scripts/demo.sh: installs what ibvr needs, builds it, generates the demo volume (a 3-D Shepp-Logan
# head phantom the project makes itself), bakes it with default settings and shows it: ibvr-view
# with a display; without one, an orbit of PNGs and a contact sheet, and where they are.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root"
bash scripts/deps.sh
bash scripts/build.sh "$root/build" -DIBVR_BUILD_TESTS=OFF -DIBVR_BUILD_BENCH=OFF
out=${IBVR_DEMO_DIR:-$root/demo-out}
mkdir -p "$out"
bake=$root/build/baker/ibvr-bake
render=$root/build/samples/render/ibvr-render
view=$root/build/samples/view/ibvr-view
"$bake" demo-volume -o "$out/demo.nrrd"
"$bake" bake "$out/demo.nrrd" --tf demo -o "$out/demo.olf"
"$bake" verify "$out/demo.olf"
"$bake" inspect "$out/demo.olf" | head -8
if [ -n "${DISPLAY:-}" ] && [ -x "$view" ]; then
  echo "demo: opening ibvr-view (drag to orbit, wheel to zoom, H for stats, Esc to quit)"
  exec "$view" "$out/demo.olf" --background 0.08,0.08,0.1
fi
rm -rf "$out/orbit"
"$render" "$out/demo.olf" --views rings:1:30 --size 384x384 --over 0.08,0.08,0.1 -o "$out/orbit"
/usr/bin/python3 - "$out/orbit" "$out/contact_sheet.png" <<'PY'
import glob, sys
from PIL import Image
files = sorted(glob.glob(sys.argv[1] + "/view_*.png"))
ims = [Image.open(f).convert("RGB") for f in files]
w, h = ims[0].size
cols = 4
rows = (len(ims) + cols - 1) // cols
sheet = Image.new("RGB", (cols * w // 2, rows * h // 2))
for k, im in enumerate(ims):
    sheet.paste(im.resize((w // 2, h // 2)), ((k % cols) * w // 2, (k // cols) * h // 2))
sheet.save(sys.argv[2])
PY
echo "demo: no display; rendered an orbit of $(ls "$out/orbit"/view_*.png | wc -l) PNGs in $out/orbit"
echo "demo: contact sheet: $out/contact_sheet.png"
echo "demo: to look around interactively on a machine with a display: $view $out/demo.olf"
