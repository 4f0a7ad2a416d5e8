#!/bin/bash
# bench/compare_shaded.sh: ibvr's shaded ray caster (`ibvr-bake truth --shade`) against VTK's shaded
# GPU ray caster (vtkOpenGLGPUVolumeRayCastMapper, peers/vtk_render.py --shade, Mesa llvmpipe under
# Xvfb) on the shared volumes: PSNR of the shaded pair, and of the same pair unshaded beside it, so
# what shading adds to the difference is told apart from what the two renderers differ in anyway.
#
# usage: bench/compare_shaded.sh [-dir WORKDIR] [-cases "ct_head ct_chest ct_tooth bonsai"] [-size N]
#          [-bake PATH]
#
# Both read the same centred volume (bench/peer_cases.py center), the same TF text file and camera
# (box centre from direction (0.3,-1,0.4), fov 30), step half the smallest spacing; shading with
# VTK's volume-property defaults in both (ambient 0.1, diffuse 0.7, specular 0.2, power 10: ibvr's
# defaults are those), VTK's default headlight. Images: float premultiplied RGBA (ibvr --format
# float, VTK's read-back .premult.npy, 8-bit), PSNR over black, RGB (peers/imgtool.py psnr); the
# difference images are written as WORKDIR/CASE_{plain,shaded}_diff.png.
set -euo pipefail
HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
ROOT="$(cd "$HERE/.." && pwd)"
PEERS="${IBVR_PEERS:-${IBVR_DATA:+$IBVR_DATA/../peers}}"
DATA="${IBVR_DATA:?set IBVR_DATA to the shared data folder (it holds volumes/)}"
PY=/usr/bin/python3
DIR=shaded_out CASES="ct_head ct_chest ct_tooth bonsai" SIZE=256
BAKE="${IBVR_BAKE:-}"
. "$HERE/timing_lib.sh"  # compare_options, compare_find_bake
compare_options compare_shaded.sh "" "$@"
compare_find_bake compare_shaded.sh
$PY -c "import vtk" 2>/dev/null || { echo "compare_shaded.sh: python3-vtk9 missing (apt-get install python3-vtk9 xvfb xauth)" >&2; exit 1; }
mkdir -p "$DIR"
declare -A FILES=([ct_head]=ct_head_headsq_64x64x93_int16.nrrd [ct_chest]=ct_chest_lidc2_256x256x133_uint8.nrrd
                  [ct_tooth]=ct_tooth_103x94x161_uint8.nrrd [bonsai]=ct_bonsai_256x256x256_uint8.nrrd)
echo "# $(date -u +%FT%TZ) ${SIZE}x${SIZE}; ibvr-bake: $BAKE"
printf "%-10s %14s %14s\n" case "plain_psnr_dB" "shaded_psnr_dB"
for c in $CASES; do
  src="$DATA/volumes/${FILES[$c]:?unknown case $c}"
  vol="$DIR/$c.nrrd" tf="$DIR/$c.tf.txt"
  [ -f "$vol" ] || $PY "$HERE/peer_cases.py" center "$src" "$vol"
  $PY "$HERE/peer_cases.py" tf "$c" "$tf"
  read -r E0 E1 E2 A0 A1 A2 U0 U1 U2 < <($PY "$HERE/peer_cases.py" view "$vol")
  step=$($PY -c "import sys; sys.path.insert(0, '$PEERS'); import nrrdio; _, h = nrrdio.read('$vol'); \
print('%.9g' % (0.5 * min(nrrdio.volume_geometry(h)[1])))")
  cam=(--eye "$E0,$E1,$E2" --at "$A0,$A1,$A2" --up "$U0,$U1,$U2" --fov 30 --size "${SIZE}x${SIZE}" --step "$step")
  vcam=(--eye "$E0" "$E1" "$E2" --at "$A0" "$A1" "$A2" --up "$U0" "$U1" "$U2" --fov 30 --size "$SIZE" "$SIZE" --step "$step")
  row=()
  for mode in plain shaded; do
    flag=(); [ "$mode" = shaded ] && flag=(--shade)
    "$BAKE" truth "$vol" --tf "$tf" "${cam[@]}" "${flag[@]}" --format float -o "$DIR/${c}_${mode}_ibvr.npy" 2>/dev/null
    $PY "$PEERS/vtk_render.py" --mapper gpu --vol "$vol" --tf "$tf" --out "$DIR/${c}_${mode}_vtk" "${vcam[@]}" \
      "${flag[@]}" --reps 1 >/dev/null 2>&1
    p=$($PY "$PEERS/imgtool.py" psnr "$DIR/${c}_${mode}_ibvr.npy" "$DIR/${c}_${mode}_vtk_gpu.premult.npy" \
          --diff "$DIR/${c}_${mode}_diff.png" | awk '{print $2}')
    row+=("$p")
  done
  printf "%-10s %14s %14s\n" "$c" "${row[0]}" "${row[1]}"
done
