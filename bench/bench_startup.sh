#!/usr/bin/env bash
# bench/bench_startup.sh: open -> first frame of a host, side by side in one run: the default
# (key-view slots allocated as the first draw needs them, fitted to the views' crops) against
# IBVR_RENDERER_ALLOCATE_ALL_SLOTS (every slot at create, as 0.1 did), each with and without
# IBVR_RENDERER_NO_THREADS (the first draw's views decoded on a helper thread, or all on the
# drawing thread), each mode in its own process so that its peak resident memory (llvmpipe keeps
# textures there) is its own.
#   bench/bench_startup.sh [-build DIR] [-dir DIR] [-size N] [-before BENCH_RUNTIME] [-cpu C] [ASSET.olf]
# Without ASSET it bakes the issue's asset once into -dir (default bench-startup/): the chest CT at
# the seed paper's configuration (540 views, rings:6:4, 20 slices, 256^2 key views, ct-bone).
# Prints, per mode, the mean of 5 starts: open, create, first draw (with glFinish), their sum,
# the slots and GPU memory after the frame, and the process's peak RSS. -before: also run another
# bench_runtime binary's BM_OpenToFirstFrame (e.g. one built from an older commit with this
# benchmark added) in the same run, as "before". -cpu C: pin every process to CPU C (taskset;
# steadier on machines whose cores differ in speed; a helper thread then shares that CPU).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=$root/build dir=$root/bench-startup size=256 asset= before= cpu=
while [ $# -gt 0 ]; do
  case "$1" in
    -build) build=$2; shift 2 ;;
    -dir) dir=$2; shift 2 ;;
    -size) size=$2; shift 2 ;;
    -before) before=$2; shift 2 ;;
    -cpu) cpu=$2; shift 2 ;;
    -h|--help) sed -n '2,16p' "$0"; exit 0 ;;
    *) asset=$1; shift ;;
  esac
done
source "$root/bench/timing_lib.sh"
bench=$build/bench/bench_runtime
[ -x "$bench" ] || { echo "bench_startup.sh: $bench missing (configure with -DIBVR_BUILD_BENCH=ON)" >&2; exit 1; }
if [ -z "$asset" ]; then
  data=${IBVR_DATA:-$root/../shared/data}
  vol=$data/volumes/ct_chest_lidc2_256x256x133_uint8.nrrd
  [ -f "$vol" ] || { echo "bench_startup.sh: $vol missing (set IBVR_DATA)" >&2; exit 1; }
  mkdir -p "$dir"
  asset=$dir/chest_rings_6_4.olf
  [ -f "$asset" ] || "$build/baker/ibvr-bake" bake "$vol" --tf ct-bone --views rings:6:4 --slices 20 \
    --size 256x256 -o "$asset"
fi
echo "asset: $asset ($(du -h "$asset" | cut -f1)); output ${size}x${size}; other load: $(busy)% of the CPUs"
printf '%-22s %8s %9s %8s %8s %6s %8s %9s\n' mode open_ms create_ms draw_ms total_ms slots tex_MiB peak_MiB
pin=()
[ -n "$cpu" ] && pin=(taskset -c "$cpu")
# run BINARY ALL THREADS MODE: one process, one mode, one line of the table (THREADS empty: a
# binary from before the threads argument).
run() {
  local line filter="BM_OpenToFirstFrame/size:$size/allocate_all:$2/"
  [ -n "$3" ] && filter+="threads:$3/"
  line=$(IBVR_BENCH_ASSET=$asset "${pin[@]}" "$1" --benchmark_filter="$filter" \
    --benchmark_format=csv 2>/dev/null | tail -1)
  # CSV: name,iterations,real_time,cpu_time,time_unit,bytes,items,label,error_occurred,error_message, then the
  # counters in alphabetical order: create_ms,draw_ms,open_ms,peak_rss_MiB,slots,texture_MiB[,views_wanted]
  IFS=, read -r _ _ real _ _ _ _ _ _ _ create draw open peak slots tex _ <<< "$line"
  printf '%-22s %8.1f %9.1f %8.1f %8.1f %6.0f %8.1f %9.0f\n' "$4" "$open" "$create" "$draw" "$real" "$slots" "$tex" "$peak"
}
[ -n "$before" ] && run "$before" 0 "" "before"
run "$bench" 0 0 "as needed, no threads"
run "$bench" 0 1 "as needed (default)"
run "$bench" 1 0 "all slots, no threads"
run "$bench" 1 1 "allocate_all_slots"
