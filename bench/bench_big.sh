#!/bin/bash
# bench/bench_big.sh: the out-of-core benchmark of issue 18. Bakes a volume far larger than the
# ray caster's old in-memory copy could hold, reports wall time and the peak anonymous memory of all
# its processes (RssAnon + RssShmem of every process of the run, sampled from /proc every 0.2 s, so
# MPI ranks and children count), then checks the key views at the key cameras against
# `ibvr-bake truth` of the same volume (PSNR, RGB over black, peak 1; target >= 38 dB).
#
# usage: bench/bench_big.sh [-dir WORKDIR] [-tf TF] [-views SPEC] [-slices K] [-size WxH]
#          [-np N] [-threads T] [-bake-args "..."] VOLUME
#
# The 8 GiB volume of the issue (not data, a generator; needs /usr/bin/python3 with numpy):
#   /usr/bin/python3 bench/make_big_volume.py $IBVR_DATA/volumes/ct_chest_lidc2_256x256x133_uint8.nrrd \
#       big/chest.nhdr --size 2048x2048x1024
#   bench/bench_big.sh -dir big/out big/chest.nhdr
# Defaults: --tf ct-skin --views sphere:24 --slices 8 --size 256x256, one process with all cores
# (-np N runs `mpirun -np N`). Results in docs/benchmarks.md ("Volumes larger than memory").
set -euo pipefail
HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
ROOT="$(cd "$HERE/.." && pwd)"
PY=/usr/bin/python3
DIR=big_out TF=ct-skin VIEWS=sphere:24 SLICES=8 SIZE=256x256 NP=0 THREADS=0 BAKE_ARGS=""
while [ $# -gt 0 ]; do
  case "$1" in
    -dir) DIR=$2; shift 2;;
    -tf) TF=$2; shift 2;;
    -views) VIEWS=$2; shift 2;;
    -slices) SLICES=$2; shift 2;;
    -size) SIZE=$2; shift 2;;
    -np) NP=$2; shift 2;;
    -threads) THREADS=$2; shift 2;;
    -bake-args) BAKE_ARGS=$2; shift 2;;
    -h|--help) sed -n '2,17p' "$0"; exit 0;;
    -*) echo "bench_big.sh: unknown option $1" >&2; exit 2;;
    *) break;;
  esac
done
VOL=${1:?usage: bench/bench_big.sh [options] VOLUME (see --help)}
newest() { ls -t "$@" 2>/dev/null | head -1; }
BAKE=${IBVR_BAKE:-$(newest "$ROOT"/build*/baker/ibvr-bake)}
RENDER=${IBVR_RENDER:-$(newest "$ROOT"/build*/samples/render/ibvr-render)}
[ -x "$BAKE" ] || { echo "bench_big.sh: ibvr-bake not found (build it or set IBVR_BAKE)" >&2; exit 1; }
[ -x "$RENDER" ] || { echo "bench_big.sh: ibvr-render not found (build it or set IBVR_RENDER)" >&2; exit 1; }
mkdir -p "$DIR"
ASSET="$DIR/big.olf"
rm -f "$ASSET"
threads=()
[ "$THREADS" -gt 0 ] && threads=(--threads "$THREADS")
cmd=("$BAKE" bake "$VOL" --tf "$TF" --views "$VIEWS" --slices "$SLICES" --size "$SIZE" "${threads[@]}" $BAKE_ARGS -o "$ASSET")
[ "$NP" -gt 0 ] && cmd=(mpirun --allow-run-as-root --oversubscribe -np "$NP" "${cmd[@]}")

# Peak of the sum over every process in the bake's session.
sample_peak() {  # SID OUTFILE
  local sid=$1 out=$2 peak=0 peak_file=0
  while kill -0 "$sid" 2>/dev/null; do
    local anon=0 file=0
    for pid in $(ps -s "$sid" -o pid= 2>/dev/null); do
      read -r a f < <(awk '/^RssAnon:/{a=$2} /^RssShmem:/{s=$2} /^RssFile:/{f=$2} END{print a+s, f+0}' \
                      "/proc/$pid/status" 2>/dev/null || echo "0 0")
      anon=$((anon + a)); file=$((file + f))
    done
    [ "$anon" -gt "$peak" ] && peak=$anon
    [ "$file" -gt "$peak_file" ] && peak_file=$file
    echo "$peak $peak_file" > "$out"
    sleep 0.2
  done
}
echo "\$ ${cmd[*]}" | tee "$DIR/bake.log"
t0=$(date +%s.%N)
setsid "${cmd[@]}" >> "$DIR/bake.log" 2>&1 &
bake_pid=$!
sample_peak "$bake_pid" "$DIR/peak.txt" &
sampler=$!
rc=0
wait "$bake_pid" || rc=$?
t1=$(date +%s.%N)
wait "$sampler" 2>/dev/null || true
tail -5 "$DIR/bake.log"
[ "$rc" -eq 0 ] || { echo "bench_big.sh: bake failed (rc $rc), see $DIR/bake.log" >&2; exit 1; }
read -r peak_kib peak_file_kib < "$DIR/peak.txt"
wall=$(awk -v a="$t0" -v b="$t1" 'BEGIN{printf "%.1f", b-a}')

# Key views at the key cameras (the runtime at each key camera draws that key view) against truth.
"$BAKE" inspect --json "$ASSET" | "$PY" -c 'import json,sys; json.dump(json.load(sys.stdin)["cameras"], open(sys.argv[1], "w"))' "$DIR/key.json"
rm -rf "$DIR/lf" "$DIR/truth"
"$RENDER" "$ASSET" --views "$DIR/key.json" --over 0,0,0 -o "$DIR/lf" > /dev/null
t2=$(date +%s.%N)
"$BAKE" truth "$VOL" --tf "$TF" --views "$DIR/key.json" --over 0,0,0 "${threads[@]}" -o "$DIR/truth" 2>> "$DIR/truth.log"
t3=$(date +%s.%N)
quality=$("$PY" "$HERE/quality_metrics.py" --quiet --label key_views "$DIR/lf" "$DIR/truth")
printf 'volume\t%s (%s bytes on disk)\n' "$VOL" "$(du -bc "$VOL" "${VOL%.*}.raw" 2>/dev/null | tail -1 | cut -f1)"
printf 'bake\t%s s wall, peak anonymous %.0f MiB (all processes), peak file-backed resident %.0f MiB\n' \
  "$wall" "$(awk -v k="$peak_kib" 'BEGIN{print k/1024}')" "$(awk -v k="$peak_file_kib" 'BEGIN{print k/1024}')"
printf 'truth\t%s s for %s views\n' "$(awk -v a="$t2" -v b="$t3" 'BEGIN{printf "%.1f", b-a}')" \
  "$("$PY" -c 'import json,sys; print(len(json.load(open(sys.argv[1]))))' "$DIR/key.json")"
printf 'quality\t%s\n' "$quality"
