#!/bin/bash
# bench/speed_views.sh: the ray caster against VTK's fixed-point CPU ray caster on a view set, the
# measurement of issue 18 part 3, side by side in one run: `ibvr-bake truth --views sphere:N` of the
# 256^3 bonsai at 256x256 (its wall time with volume loading, setup and PNG writing, divided by N,
# and its own "s rendering" divided by N) against vtkFixedPointVolumeRayCastMapper's median frame
# (peers/vtk_render.py, the same cameras, step and threads; median over K of the N views of each
# view's median of R renders after the first), in M alternating rounds. Prints per-view seconds
# and the ratios per round, then their medians.
#
# usage: bench/speed_views.sh [-dir WORKDIR] [-views N] [-vtk-views K] [-reps R] [-rounds M] [-nt THREADS]
#                             [-step S] [-size PX] [-bake PATH] [-cpu LIST]
# -cpu LIST pins both renderers to those CPUs (taskset), e.g. -cpu 0,1.
set -euo pipefail
HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
ROOT="$(cd "$HERE/.." && pwd)"
PEERS="${IBVR_PEERS:-${IBVR_DATA:+$IBVR_DATA/../peers}}"
DATA="${IBVR_DATA:-}"
PY=/usr/bin/python3
DIR=speed_views_out VIEWS=64 VTK_VIEWS=8 REPS=3 ROUNDS=3 NT=2 STEP=0.5 SIZE=256 CPU=
BAKE="${IBVR_BAKE:-}"
while [ $# -gt 0 ]; do
  case "$1" in
    -dir) DIR=$2; shift 2;;
    -views) VIEWS=$2; shift 2;;
    -vtk-views) VTK_VIEWS=$2; shift 2;;
    -reps) REPS=$2; shift 2;;
    -rounds) ROUNDS=$2; shift 2;;
    -nt) NT=$2; shift 2;;
    -step) STEP=$2; shift 2;;
    -size) SIZE=$2; shift 2;;
    -bake) BAKE=$2; shift 2;;
    -cpu) CPU=$2; shift 2;;
    -h|--help) sed -n '2,12p' "$0"; exit 0;;
    *) echo "speed_views.sh: unknown option $1" >&2; exit 2;;
  esac
done
[ -n "$DATA" ] || { echo "speed_views.sh: set IBVR_DATA to the shared data folder (it holds volumes/)" >&2; exit 1; }
if [ -z "$BAKE" ]; then
  # build/ first: other build* folders may hold sanitizer builds.
  for b in "$ROOT"/build/baker/ibvr-bake "$ROOT"/build*/baker/ibvr-bake; do [ -x "$b" ] && BAKE=$b && break; done
fi
[ -x "$BAKE" ] || { echo "speed_views.sh: ibvr-bake not found (pass -bake PATH)" >&2; exit 1; }
$PY -c "import vtk" 2>/dev/null || { echo "speed_views.sh: python3-vtk9 missing (apt-get install -y python3-vtk9 xvfb xauth)" >&2; exit 1; }
PIN=()
[ -z "$CPU" ] || PIN=(taskset -c "$CPU")
mkdir -p "$DIR"
SRC="$DATA/volumes/ct_bonsai_256x256x256_uint8.nrrd"
[ -f "$SRC" ] || { echo "speed_views.sh: $SRC missing (set IBVR_DATA)" >&2; exit 1; }
VOL="$DIR/bonsai.nrrd"
[ -f "$VOL" ] || $PY "$HERE/peer_cases.py" center "$SRC" "$VOL"
TF="$DIR/bonsai.tf.txt"
$PY "$HERE/peer_cases.py" tf bonsai "$TF"

. "$HERE/timing_lib.sh"  # busy
B=$(busy)
echo "# $(date -u +%FT%TZ) $(nproc) cpus, bonsai 256^3, sphere:$VIEWS at ${SIZE}x${SIZE}, step $STEP, $NT threads; cpu busy before start: ${B}%"
echo "# ibvr-bake: $BAKE"
[ "$B" -lt 10 ] || echo "# WARNING: other processes are using the CPUs; absolute times are inflated (ratios less so)"

# The VTK views: K of the N cameras, evenly spaced (from the view set ibvr-bake writes).
cameras() {
  $PY - "$DIR/ibvr/views.json" "$VTK_VIEWS" <<'EOF'
import json, sys
views = json.load(open(sys.argv[1]))["views"]
k = max(1, min(int(sys.argv[2]), len(views)))
for i in range(k):
    v = views[i * len(views) // k]
    print(*v["eye"], *v["at"], *v["up"], v["fov_deg"])
EOF
}
median() { sort -g | awk '{v[NR]=$1} END{print (NR%2) ? v[(NR+1)/2] : (v[NR/2]+v[NR/2+1])/2}'; }

# Rounds alternate the two renderers, so that a change of the machine's speed hits both alike.
ratios_wall=() ratios_render=()
for round in $(seq "$ROUNDS"); do
  rm -rf "$DIR/ibvr"
  start=$(date +%s.%N)
  line=$("${PIN[@]}" "$BAKE" truth "$VOL" --tf "$TF" --views "sphere:$VIEWS" --size "${SIZE}x${SIZE}" --step "$STEP" \
           --threads "$NT" -o "$DIR/ibvr" 2>&1 | tail -1)
  end=$(date +%s.%N)
  render=$(sed -n 's/.* \([0-9.]*\) s rendering.*/\1/p' <<<"$line")
  [ "$round" -gt 1 ] || echo "# ibvr: $line"
  meds=()
  while read -r E0 E1 E2 A0 A1 A2 U0 U1 U2 FOV; do
    m=$("${PIN[@]}" $PY "$PEERS/vtk_render.py" --mapper fixed --vol "$VOL" --tf "$TF" --out "$DIR/vtk" \
          --eye "$E0" "$E1" "$E2" --at "$A0" "$A1" "$A2" --up "$U0" "$U1" "$U2" --fov "$FOV" --size "$SIZE" "$SIZE" \
          --step "$STEP" --threads "$NT" --reps "$REPS" 2>/dev/null | sed -n 's/^vtk_fixed.*median_s=\([^ ]*\).*/\1/p')
    meds+=("$m")
  done < <(cameras)
  vtk=$(printf '%s\n' "${meds[@]}" | median)
  read -r wall per rw rr < <(awk -v s="$start" -v e="$end" -v r="$render" -v n="$VIEWS" -v v="$vtk" 'BEGIN{
    w = (e - s) / n; p = r / n; printf "%.4f %.4f %.3f %.3f\n", w, p, v / w, v / p }')
  echo "round $round: ibvr $wall s/view wall ($per rendering); vtk fixed point median frame $vtk s over ${#meds[@]} views: ${rw}x on wall, ${rr}x on rendering"
  ratios_wall+=("$rw") ratios_render+=("$rr")
done
echo "speedup vs VTK fixed point, median of $ROUNDS rounds: $(printf '%s\n' "${ratios_wall[@]}" | median)x on wall time (loading, setup, PNG included), $(printf '%s\n' "${ratios_render[@]}" | median)x on rendering (target >= 3x on wall)"
