#!/usr/bin/env bash
# bench/bench_bake.sh: issue 4's "what it must show", end to end with the CLI.
#  1. Key views at the key cameras vs `ibvr-bake truth` for the same cameras (PSNR over black, RGB,
#     peak 1, mean over views and the worst view), per shared CT volume: outer proxy, and a proxy
#     clipped through the middle with the same --clip given to truth ("clip"; "clip-S" is the same
#     from the slices alone, without the front slices).
#  2. The paper's head configuration (--views rings:6:4 --slices 20 --size 256x256, 540 views) baked
#     in one process on the shared CT chest: time per stage and the asset size.
# Usage: bench/bench_bake.sh [-b BUILD_DIR] [-o OUT_DIR] [-v VIEWS_FOR_PSNR]
# Needs IBVR_DATA (default /work/shared/data) and Debian's /usr/bin/python3 with numpy + PIL.
set -euo pipefail
BUILD=build
OUT=$(mktemp -d)
PSNR_VIEWS=sphere:24
while getopts "b:o:v:" opt; do
  case $opt in
    b) BUILD=$OPTARG ;;
    o) OUT=$OPTARG ;;
    v) PSNR_VIEWS=$OPTARG ;;
    *) exit 2 ;;
  esac
done
BAKE=$BUILD/baker/ibvr-bake
DATA=${IBVR_DATA:-/work/shared/data}/volumes
mkdir -p "$OUT"
echo "# ibvr-bake $($BAKE --version) on $(nproc) cores; output in $OUT"

psnr() {  # psnr KEYDIR TRUTHDIR -> "mean worst"
  /usr/bin/python3 - "$1" "$2" <<'PY'
import sys, glob, os
import numpy as np
from PIL import Image
def load(p):
    a = np.asarray(Image.open(p).convert("RGBA"), dtype=np.float64) / 255.0
    return a[..., :3] * a[..., 3:4]          # premultiplied = over black
vals = []
for k in sorted(glob.glob(os.path.join(sys.argv[1], "view_[0-9][0-9][0-9][0-9].png"))):
    t = os.path.join(sys.argv[2], os.path.basename(k))
    mse = np.mean((load(k) - load(t)) ** 2)
    vals.append(99.0 if mse == 0 else 10 * np.log10(1.0 / mse))
print(f"{np.mean(vals):.2f} {np.min(vals):.2f} {len(vals)}")
PY
}

declare -A TF=( [ct_head_headsq_64x64x93_int16]=ct-bone [ct_chest_lidc2_256x256x133_uint8]=ct-bone
                [ct_tooth_103x94x161_uint8]=generic )
declare -A CLIP=( [ct_head_headsq_64x64x93_int16]="0,1,0,0" [ct_chest_lidc2_256x256x133_uint8]="0,1,0,0"
                  [ct_tooth_103x94x161_uint8]="1,0,0,0" )
printf "%-34s %-8s %-7s %10s %10s %6s\n" volume tf proxy mean_dB worst_dB views
for name in ct_head_headsq_64x64x93_int16 ct_chest_lidc2_256x256x133_uint8 ct_tooth_103x94x161_uint8; do
  vol=$DATA/$name.nrrd; tf=${TF[$name]}; d=$OUT/$name
  mkdir -p "$d/slices"
  $BAKE slices "$vol" --tf "$tf" --views "$PSNR_VIEWS" --slices 20 -o "$d/slices" 2>/dev/null
  $BAKE truth "$vol" --tf "$tf" --views "$PSNR_VIEWS" -o "$d/truth" 2>/dev/null
  $BAKE truth "$vol" --tf "$tf" --views "$PSNR_VIEWS" --clip="${CLIP[$name]}" -o "$d/truth_clip" 2>/dev/null
  $BAKE proxy "$vol" --tf "$tf" -o "$d/proxy.ply" 2>"$d/proxy.log"
  $BAKE proxy "$vol" --tf "$tf" --clip="${CLIP[$name]}" -o "$d/proxy_clip.ply" 2>"$d/proxy_clip.log"
  $BAKE keyviews "$d/slices" --proxy "$d/proxy.ply" -o "$d/keys" 2>/dev/null
  $BAKE keyviews "$d/slices" --proxy "$d/proxy_clip.ply" -o "$d/keys_clip" 2>/dev/null
  read -r m w n <<<"$(psnr "$d/keys" "$d/truth")"
  printf "%-34s %-8s %-7s %10s %10s %6s\n" "$name" "$tf" outer "$m" "$w" "$n"
  read -r m w n <<<"$(psnr "$d/keys_clip" "$d/truth_clip")"
  printf "%-34s %-8s %-7s %10s %10s %6s\n" "$name" "$tf" "clip" "$m" "$w" "$n"
  # The same slices without their front slices (RAYSLICES.md 2.1): what the clipped key views were
  # before front slices, for comparison in the same run.
  mkdir -p "$d/slices_lean"
  for v in "$d"/slices/view_*/; do ln -sfn "$v" "$d/slices_lean/$(basename "$v")"; done
  /usr/bin/python3 -c 'import json,sys; j=json.load(open(sys.argv[1]))
for v in j["views"]:
    v.pop("content_depth", None)  # it comes from the front slices (RAYSLICES.md 2.2)
    for s in v["slices"]: s.pop("front", None)
json.dump(j, open(sys.argv[2], "w"))' "$d/slices/views.json" "$d/slices_lean/views.json"
  $BAKE keyviews "$d/slices_lean" --proxy "$d/proxy_clip.ply" -o "$d/keys_clip_lean" 2>/dev/null
  read -r m w n <<<"$(psnr "$d/keys_clip_lean" "$d/truth_clip")"
  printf "%-34s %-8s %-7s %10s %10s %6s\n" "$name" "$tf" "clip-S" "$m" "$w" "$n"
done

echo "# paper head configuration on the CT chest (one process, slices in memory):"
/usr/bin/time -f "wall %e s, max RSS %M KB" \
  $BAKE bake "$DATA/ct_chest_lidc2_256x256x133_uint8.nrrd" --tf ct-bone --views rings:6:4 --slices 20 \
  --size 256x256 -o "$OUT/chest_rings.olf"
ls -l "$OUT/chest_rings.olf"
