#!/bin/bash
# bench/compare_truth.sh: ibvr's ray caster against teem-miter (the seed paper's renderer), same
# volume, transfer function and camera: PSNR over black of full renders AND of ray slices, per case.
#
# usage: bench/compare_truth.sh [-dir WORKDIR] [-cases "phantom ct_head ct_chest ct_tooth"]
#          [-size N] [-slice-size N] [-slices K] [-bake PATH] [-nt THREADS]
#
# How it compares (the reference renderers' README in $IBVR_PEERS, "Making comparisons fair"):
# - Every volume is rewritten once with 'space directions' + a centred 'space origin'
#   (bench/peer_cases.py center) and BOTH renderers read that file, so voxels sit at the same
#   world points. The TF is one text file (peers' format) read by both: ibvr directly, miter
#   through tf.py to-miter (4096 bins over the volume's value range, nearest bin).
# - Camera: box centre seen from direction (0.3,-1,0.4), fov 30, so miter's cos(theta) step
#   effect (it steps along N, ibvr along each ray) stays below the 8-bit floor.
# - Step: half the smallest voxel spacing (0.005 for the 128^3 phantom as in peers/bench.sh),
#   the same number for both; first sample on the near/slice plane in both; no shading; early
#   ray termination off in both (miter -n1 1.0, ibvr --no-early-termination).
# - Images: float premultiplied RGBA (miter's .premult.nrrd via imgtool miter2png, ibvr's
#   --format float / --npy .npy), scored with peers/imgtool.py psnr (RGB, peak 1).
# - Ray slices: miter_rayslices.sh -n K (d_k = dmin + k (dmax-dmin)/K, near plane moved) against
#   `ibvr-bake slices --slices K` (one pass per ray); the last slices can be empty in both, PSNR inf.
set -euo pipefail
HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
ROOT="$(cd "$HERE/.." && pwd)"
PEERS="${IBVR_PEERS:-${IBVR_DATA:+$IBVR_DATA/../peers}}"
DATA="${IBVR_DATA:?set IBVR_DATA to the shared data folder (it holds volumes/)}"
PY=/usr/bin/python3
DIR=compare_out CASES="phantom ct_head ct_chest ct_tooth" SIZE=256 SSIZE=160 K=6 NT=2
BAKE="${IBVR_BAKE:-}"
. "$HERE/timing_lib.sh"  # compare_options, compare_find_bake
compare_options compare_truth.sh "-slice-size=SSIZE -slices=K -nt=NT" "$@"
compare_find_bake compare_truth.sh
command -v teem-miter >/dev/null || { echo "compare_truth.sh: teem-miter missing (apt-get install teem-apps)" >&2; exit 1; }
mkdir -p "$DIR"

volume_of() {
  case "$1" in
    phantom) echo "$DIR/phantom128.nrrd";;
    ct_head) echo "$DATA/volumes/ct_head_headsq_64x64x93_int16.nrrd";;
    ct_chest) echo "$DATA/volumes/ct_chest_lidc2_256x256x133_uint8.nrrd";;
    ct_tooth) echo "$DATA/volumes/ct_tooth_103x94x161_uint8.nrrd";;
    bonsai) echo "$DATA/volumes/ct_bonsai_256x256x256_uint8.nrrd";;
    *) echo "compare_truth.sh: unknown case $1" >&2; exit 2;;
  esac
}
psnr() { $PY "$PEERS/imgtool.py" psnr "$1" "$2" | awk '{print $2}'; }

echo "# $(date -u +%FT%TZ) ibvr=$BAKE image ${SIZE}x${SIZE}, slices ${K} at ${SSIZE}x${SSIZE}, fov 30, unshaded"
printf "%-9s %-8s %-10s %-10s %s\n" case image step psnr_db note
for C in $CASES; do
  SRC=$(volume_of "$C")
  VOL="$DIR/$C.nrrd"
  if [ "$C" = phantom ]; then
    [ -f "$SRC" ] || $PY "$PEERS/make_phantom.py" --size 128 "$SRC" >/dev/null
  fi
  [ -f "$SRC" ] || { echo "compare_truth.sh: $SRC missing (set IBVR_DATA)" >&2; exit 1; }
  [ -f "$VOL" ] || $PY "$HERE/peer_cases.py" center "$SRC" "$VOL"
  TF="$DIR/$C.tf.txt"
  $PY "$HERE/peer_cases.py" tf "$C" "$TF"
  read -r LO HI < <($PY "$HERE/peer_cases.py" range "$VOL")
  read -r E0 E1 E2 A0 A1 A2 U0 U1 U2 < <($PY "$HERE/peer_cases.py" view "$VOL")
  if [ "$C" = phantom ]; then
    STEP=0.005
  else
    STEP=$(awk '/^space directions/ { gsub(/[(),]/, " "); m = 1e30;
             for (i = 3; i <= NF; i++) if ($i + 0 > 0 && $i + 0 < m) m = $i + 0; printf "%.9g", m / 2 }' "$VOL")
  fi
  CAM=(--eye "$E0,$E1,$E2" --at "$A0,$A1,$A2" --up "$U0,$U1,$U2" --fov 30)
  MCAM=(-eye "$E0" "$E1" "$E2" -at "$A0" "$A1" "$A2" -up "$U0" "$U1" "$U2" -fov 30)

  # full render
  "$PEERS/miter_render.sh" -i "$VOL" -tf "$TF" -o "$DIR/${C}_miter" "${MCAM[@]}" -size "$SIZE" "$SIZE" \
    -step "$STEP" -range "$LO" "$HI" -nt "$NT" -keep-raw 0 >/dev/null
  "$BAKE" truth "$VOL" --tf "$TF" "${CAM[@]}" --size "${SIZE}x${SIZE}" --step "$STEP" --threads "$NT" \
    --no-early-termination --format float -o "$DIR/${C}_ibvr.npy" 2>/dev/null
  printf "%-9s %-8s %-10s %-10s %s\n" "$C" full "$STEP" "$(psnr "$DIR/${C}_miter.premult.nrrd" "$DIR/${C}_ibvr.npy")" \
    "ibvr --format float vs miter float"

  # ray slices
  "$PEERS/miter_rayslices.sh" -i "$VOL" -tf "$TF" -o "$DIR/${C}_mrs" "${MCAM[@]}" -size "$SSIZE" "$SSIZE" \
    -step "$STEP" -range "$LO" "$HI" -nt "$NT" -n "$K" -sheet 0 -keep-raw 0 >/dev/null
  rm -rf "$DIR/${C}_slices"
  "$BAKE" slices "$VOL" --tf "$TF" "${CAM[@]}" --size "${SSIZE}x${SSIZE}" --step "$STEP" --threads "$NT" \
    --no-early-termination --slices "$K" --npy -o "$DIR/${C}_slices" 2>/dev/null
  for k in $(seq 0 $((K - 1))); do
    m=$(printf "%s/%s_mrs_k%02d.premult.nrrd" "$DIR" "$C" "$k")
    i=$(printf "%s/%s_slices/view_0000/slice_%03d.npy" "$DIR" "$C" "$k")
    d=$(awk -v k="$k" '$1 == k { print $2 }' "$DIR/${C}_mrs_depths.txt")
    printf "%-9s %-8s %-10s %-10s %s\n" "$C" "slice$k" "$STEP" "$(psnr "$m" "$i")" "depth $d"
  done
done
