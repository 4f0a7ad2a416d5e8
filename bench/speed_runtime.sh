#!/bin/bash
# bench/speed_runtime.sh: frame time of the light field (ibvr-render) against VTK's GPU ray caster
# (vtkOpenGLGPUVolumeRayCastMapper, $IBVR_PEERS/vtk_render.py), same volume, same TF, same
# camera, same GL device (here Mesa llvmpipe), same run; prints ms per frame and the ratio.
#
# usage: bench/speed_runtime.sh [-dir WORKDIR] [-volumes "ct_head ct_chest bonsai"] [-size 512]
#          [-reps R] [-rounds N] [-vtk-step F] [-bake PATH] [-render PATH] [-rebake]
#
# Per volume V (centred with bench/peer_cases.py so VTK and ibvr place the voxels alike; TF from
# peer_cases.py tf; camera from peer_cases.py view, fov 30):
#   asset : ibvr-bake bake V --tf TF --views rings:6:4 --slices 20 --size 256x256 (540 views; kept in
#           WORKDIR and reused unless -rebake)
#   ibvr  : ibvr-render ASSET --eye.. --size SxS --repeat R: ms_per_frame = mean of R frames after the
#           first, each ended by glFinish (no read-back)
#   vtk   : vtk_render.py --mapper gpu, the same camera and size, step = half the smallest voxel
#           spacing (the step the key views were baked with: ibvr-bake's default; -vtk-step F for F times the smallest spacing),
#           --reps R: median of R renders after the first, each including the 8-bit read-back
#           (which forces the finish); under Xvfb, as the peers' README says
# bonsai_x2 (not in the default list): the bonsai at twice the resolution over the same box, 511^3
# (peer_cases.py upsample), with the bonsai's TF. Its asset uses the 256^3 bonsai's proxy
# (ibvr-bake proxy on that volume, kept as WORKDIR/bonsai_proxy.ply): the same content, and the
# wrap of a 511^3 isosurface would take most of the bake. VTK steps half ITS spacing, so it casts
# twice the samples per ray of the 256^3 case; the light field's frame should not change.
# Rounds (-rounds, default 2) are interleaved so that load changes hit both; the best round is kept.
# The read-back is in VTK's number and not in ibvr's: at 512x512 it is one 1 MiB glReadPixels,
# small against either frame, but it favours ibvr slightly. Target (issue 5): ibvr >= 10x faster.
set -euo pipefail
HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
ROOT="$(cd "$HERE/.." && pwd)"
PEERS="${IBVR_PEERS:-${IBVR_DATA:+$IBVR_DATA/../peers}}"
DATA="${IBVR_DATA:?set IBVR_DATA to the shared data folder (it holds volumes/)}"
PY=/usr/bin/python3
DIR=speed_runtime_out VOLUMES="ct_head ct_chest bonsai" SIZE=512 REPS=30 ROUNDS=2 REBAKE=0 VTK_STEP=0.5
BAKE="${IBVR_BAKE:-}" RENDER="${IBVR_RENDER:-}"
while [ $# -gt 0 ]; do
  case "$1" in
    -dir) DIR=$2; shift 2;;
    -volumes) VOLUMES=$2; shift 2;;
    -size) SIZE=$2; shift 2;;
    -reps) REPS=$2; shift 2;;
    -rounds) ROUNDS=$2; shift 2;;
    -bake) BAKE=$2; shift 2;;
    -render) RENDER=$2; shift 2;;
    -rebake) REBAKE=1; shift;;
    -vtk-step) VTK_STEP=$2; shift 2;;
    -h|--help) awk 'NR > 1 && /^#/ { sub(/^# ?/, ""); print; next } NR > 1 { exit }' "$0"; exit 0;;
    *) echo "speed_runtime.sh: unknown option $1 (see -h)" >&2; exit 2;;
  esac
done
for v in "$SIZE" "$REPS" "$ROUNDS"; do
  case "$v" in ''|*[!0-9]*|0) echo "speed_runtime.sh: -size, -reps, -rounds: positive integers (got $v)" >&2; exit 2;; esac
done
newest() { ls -t "$@" 2>/dev/null | head -n 1; }
[ -n "$BAKE" ] || BAKE=$(newest "$ROOT"/build*/baker/ibvr-bake)
[ -n "$RENDER" ] || RENDER=$(newest "$ROOT"/build*/samples/render/ibvr-render)
[ -x "$BAKE" ] || { echo "speed_runtime.sh: ibvr-bake not found (build it or pass -bake PATH)" >&2; exit 1; }
[ -x "$RENDER" ] || { echo "speed_runtime.sh: ibvr-render not found (build it or pass -render PATH)" >&2; exit 1; }
$PY -c "import vtk" 2>/dev/null || { echo "speed_runtime.sh: python3-vtk9 missing (apt-get install -y python3-vtk9 xvfb xauth)" >&2; exit 1; }
mkdir -p "$DIR"

source_of() {
  case "$1" in
    ct_head) echo "$DATA/volumes/ct_head_headsq_64x64x93_int16.nrrd";;
    ct_chest) echo "$DATA/volumes/ct_chest_lidc2_256x256x133_uint8.nrrd";;
    ct_tooth) echo "$DATA/volumes/ct_tooth_103x94x161_uint8.nrrd";;
    bonsai|bonsai_x2) echo "$DATA/volumes/ct_bonsai_256x256x256_uint8.nrrd";;
    *) return 1;;
  esac
}
. "$HERE/timing_lib.sh"  # busy, min

TSV="$DIR/speed_runtime.tsv"
printf 'dataset\tdims\tsize\tviews\ttriangles\tvtk_step\tibvr_ms\tvtk_gpu_ms\tratio\n' > "$TSV"
for name in $VOLUMES; do
  src=$(source_of "$name") || { echo "speed_runtime.sh: unknown volume $name" >&2; exit 2; }
  [ -f "$src" ] || { echo "speed_runtime.sh: $src missing (set IBVR_DATA)" >&2; exit 1; }
  vol="$DIR/$name.nrrd" tf="$DIR/$name.tf.txt" asset="$DIR/$name.olf" log="$DIR/$name.log"
  proxy_args=()
  if [ "$name" = bonsai_x2 ]; then
    base="$DIR/bonsai.nrrd" ply="$DIR/bonsai_proxy.ply"
    [ -f "$base" ] || $PY "$HERE/peer_cases.py" center "$src" "$base"
    [ -f "$vol" ] || $PY "$HERE/peer_cases.py" upsample "$base" "$vol"
    $PY "$HERE/peer_cases.py" tf bonsai "$tf"
    if [ ! -f "$ply" ]; then
      echo "== bonsai_x2: the proxy of the 256^3 bonsai ($ply)" >&2
      "$BAKE" proxy "$base" --tf "$tf" -o "$ply" > "$DIR/bonsai_proxy.log" 2>&1 \
        || { echo "speed_runtime.sh: proxy of bonsai failed (see $DIR/bonsai_proxy.log)" >&2; exit 1; }
    fi
    proxy_args=(--proxy "$ply")
  else
    [ -f "$vol" ] || $PY "$HERE/peer_cases.py" center "$src" "$vol"
    $PY "$HERE/peer_cases.py" tf "$name" "$tf"
  fi
  read -r E0 E1 E2 A0 A1 A2 U0 U1 U2 < <($PY "$HERE/peer_cases.py" view "$vol")
  if [ "$REBAKE" = 1 ] || [ ! -f "$asset" ]; then
    echo "== $name: baking $asset (rings:6:4, 20 slices, 256x256)" >&2
    "$BAKE" bake "$vol" --tf "$tf" --views rings:6:4 --slices 20 --size 256x256 "${proxy_args[@]}" -o "$asset" > "$log" 2>&1 \
      || { echo "speed_runtime.sh: bake of $name failed (see $log)" >&2; exit 1; }
  fi
  read -r views tris < <("$BAKE" inspect --json "$asset" | $PY -c '
import json, sys
j = json.load(sys.stdin)
print(len(j["cameras"]), j.get("proxy", {}).get("triangles", "nan"))')
  read -r dims step < <($PY -c '
import sys
sys.path.insert(0, sys.argv[1])
import nrrdio
arr, hdr = nrrdio.read(sys.argv[2])
axes = hdr["_axes"]  # peer_cases.py center writes "space directions" "(dx,0,0) (0,dy,0) (0,0,dz)"
sp = [max(abs(float(c)) for c in d.strip("()").split(",")) for d in axes["space directions"]]
print("x".join(str(n) for n in arr.shape[::-1]), float(sys.argv[3]) * min(sp))' "$PEERS" "$vol" "$VTK_STEP")
  B=$(busy)
  echo "# $name $dims, ${SIZE}x${SIZE}, $views views, $tris triangles, VTK step $step; cpu busy before: ${B}%" >&2
  [ "$B" -lt 10 ] || echo "# WARNING: other processes are using the CPUs; times are inflated (the ratio less so)" >&2
  ib= vt=
  for r in $(seq "$ROUNDS"); do
    t=$("$RENDER" "$asset" --eye "$E0,$E1,$E2" --at "$A0,$A1,$A2" --up "$U0,$U1,$U2" --fov 30 \
          --size "${SIZE}x${SIZE}" --repeat "$REPS" -o "$DIR/${name}_ibvr.png" | sed -n 's/^ms_per_frame=//p')
    ib=$(min "$ib" "$t")
    t=$($PY "$PEERS/vtk_render.py" --mapper gpu --vol "$vol" --tf "$tf" --out "$DIR/${name}_vtk" \
          --eye "$E0" "$E1" "$E2" --at "$A0" "$A1" "$A2" --up "$U0" "$U1" "$U2" --fov 30 \
          --size "$SIZE" "$SIZE" --step "$step" --reps "$REPS" 2>>"$log" | sed -n 's/^vtk_gpu.*median_s=\([^ ]*\).*/\1/p')
    [ -n "$t" ] || { echo "speed_runtime.sh: vtk_render.py gave no time for $name (see $log)" >&2; exit 1; }
    vt=$(min "$vt" "$(awk -v s="$t" 'BEGIN{printf "%.3f", s * 1000}')")
  done
  ratio=$(awk -v i="$ib" -v v="$vt" 'BEGIN{printf "%.1f", v / i}')
  printf '%s\t%s\t%s\t%s\t%s\t%s\t%s\t%s\t%s\n' "$name" "$dims" "$SIZE" "$views" "$tris" "$step" "$ib" "$vt" "$ratio" >> "$TSV"
  echo "$name $dims ${SIZE}^2: ibvr ${ib} ms/frame, VTK GPU ${vt} ms/frame: ibvr ${ratio}x faster (target >= 10x)"
done
echo "# table: $TSV"
column -t -s $'\t' "$TSV"
