#!/bin/bash
# bench/speed_truth.sh: speed side by side, same run, same machine: `ibvr-bake truth`, teem-miter
# and VTK's fixed-point CPU ray caster (vtkFixedPointVolumeRayCastMapper, peers/vtk_render.py) on
# the 256^3 bonsai, 256x256, the same step, the same threads; prints per-frame seconds and ratios.
#
# usage: bench/speed_truth.sh [-dir WORKDIR] [-reps R] [-nt THREADS] [-step S] [-size N] [-bake PATH]
#
# Per-frame time of each (volume loading and one-time setup excluded for all three):
#   ibvr  : the "X s rendering" of ibvr-bake's summary line, best of R processes (setup printed apart)
#   miter : teem-miter's own "rendering time", best of R (miter_render.sh's miter_s)
#   vtk   : median of R renders after the first (vtk_render.py median_s; includes read-back)
# Early ray termination: ibvr stops at transmittance 1e-4 (its default); miter gets -n1 0.9999, the
# same threshold; VTK fixed uses its own (on). Rounds are interleaved so load changes hit all alike.
set -euo pipefail
HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
ROOT="$(cd "$HERE/.." && pwd)"
PEERS="${IBVR_PEERS:-${IBVR_DATA:+$IBVR_DATA/../peers}}"
DATA="${IBVR_DATA:?set IBVR_DATA to the shared data folder (it holds volumes/)}"
PY=/usr/bin/python3
DIR=speed_out REPS=3 NT=2 STEP=0.5 SIZE=256
BAKE="${IBVR_BAKE:-}"
while [ $# -gt 0 ]; do
  case "$1" in
    -dir) DIR=$2; shift 2;;
    -reps) REPS=$2; shift 2;;
    -nt) NT=$2; shift 2;;
    -step) STEP=$2; shift 2;;
    -size) SIZE=$2; shift 2;;
    -bake) BAKE=$2; shift 2;;
    -h|--help) sed -n '2,15p' "$0"; exit 0;;
    *) echo "speed_truth.sh: unknown option $1" >&2; exit 2;;
  esac
done
if [ -z "$BAKE" ]; then
  # build/ first: the other build* folders may hold sanitizer or fuzz builds (ASan is ~3x slower).
  for b in "$ROOT"/build/baker/ibvr-bake "$ROOT"/build*/baker/ibvr-bake; do [ -x "$b" ] && BAKE=$b && break; done
fi
[ -x "$BAKE" ] || { echo "speed_truth.sh: ibvr-bake not found (pass -bake PATH)" >&2; exit 1; }
command -v teem-miter >/dev/null || { echo "speed_truth.sh: teem-miter missing (apt-get install teem-apps)" >&2; exit 1; }
HAVE_VTK=1
$PY -c "import vtk" 2>/dev/null || { HAVE_VTK=0; echo "# python3-vtk9 missing: VTK column skipped (apt-get install -y python3-vtk9 xvfb xauth)"; }
mkdir -p "$DIR"
SRC="$DATA/volumes/ct_bonsai_256x256x256_uint8.nrrd"
[ -f "$SRC" ] || { echo "speed_truth.sh: $SRC missing (set IBVR_DATA)" >&2; exit 1; }
VOL="$DIR/bonsai.nrrd"
[ -f "$VOL" ] || $PY "$HERE/peer_cases.py" center "$SRC" "$VOL"
TF="$DIR/bonsai.tf.txt"
$PY "$HERE/peer_cases.py" tf bonsai "$TF"
read -r E0 E1 E2 A0 A1 A2 U0 U1 U2 < <($PY "$HERE/peer_cases.py" view "$VOL")

. "$HERE/timing_lib.sh"  # busy, min
B=$(busy)
echo "# $(date -u +%FT%TZ) $(nproc) cpus, bonsai 256^3, ${SIZE}x${SIZE}, step $STEP, $NT threads; cpu busy before start: ${B}%"
echo "# ibvr-bake: $BAKE"
[ "$B" -lt 10 ] || echo "# WARNING: other processes are using the CPUs; absolute times are inflated (ratios less so)"

ib= ms= vt= setup=
for r in $(seq "$REPS"); do
  line=$("$BAKE" truth "$VOL" --tf "$TF" --eye "$E0,$E1,$E2" --at "$A0,$A1,$A2" --up "$U0,$U1,$U2" --fov 30 \
           --size "${SIZE}x${SIZE}" --step "$STEP" --threads "$NT" --over 0,0,0 -o "$DIR/ibvr.png" 2>&1 | tail -1)
  t=$(sed -n 's/.* \([0-9.]*\) s rendering.*/\1/p' <<<"$line")
  setup=$(sed -n 's/.*(+\([0-9.]*\) s setup).*/\1/p' <<<"$line")
  ib=$(min "$ib" "$t")
  line=$("$PEERS/miter_render.sh" -i "$VOL" -tf "$TF" -o "$DIR/miter" -eye "$E0" "$E1" "$E2" -at "$A0" "$A1" "$A2" \
           -up "$U0" "$U1" "$U2" -fov 30 -size "$SIZE" "$SIZE" -step "$STEP" -nt "$NT" -n1 0.9999 -keep-raw 0)
  ms=$(min "$ms" "$(sed -n 's/.*miter_s=\([^ ]*\).*/\1/p' <<<"$line")")
done
if [ "$HAVE_VTK" = 1 ]; then
  vt=$($PY "$PEERS/vtk_render.py" --mapper fixed --vol "$VOL" --tf "$TF" --out "$DIR/vtk" --eye "$E0" "$E1" "$E2" \
         --at "$A0" "$A1" "$A2" --up "$U0" "$U1" "$U2" --fov 30 --size "$SIZE" "$SIZE" --step "$STEP" \
         --threads "$NT" --reps $((REPS * 3)) 2>/dev/null | sed -n 's/^vtk_fixed.*median_s=\([^ ]*\).*/\1/p')
fi
echo "ibvr_s=$ib (setup ${setup}s) miter_s=$ms vtk_fixed_s=${vt:-n/a}"
awk -v i="$ib" -v m="$ms" -v v="${vt:-0}" 'BEGIN{
  printf "speedup vs teem-miter: %.1fx (target >= 20x)\n", m / i;
  if (v > 0) printf "speedup vs VTK fixed point: %.2fx (target >= 2x)\n", v / i }'
if [ -f "$DIR/miter.premult.nrrd" ]; then
  echo "psnr ibvr(8-bit png) vs miter: $($PY "$PEERS/imgtool.py" psnr "$DIR/miter.premult.nrrd" "$DIR/ibvr.png" | awk '{print $2}') dB"
fi
