#!/usr/bin/env bash
# scripts/fuzz.sh HOURS | --per-target SECONDS [--jobs N] [--targets "a b ..."]
#
# Builds the libFuzzer targets (clang, ASan + UBSan, fuzz/) and runs every one of them on its seed
# corpus (tests/corpus/...):
#   HOURS                  a CPU budget in hours, shared equally by the targets (e.g. 1 or 0.5);
#   --per-target SECONDS   each target for that long (CI: scripts/test.sh runs 30 s each).
# Every input gets at most IBVR_FUZZ_TIMEOUT seconds (default 5): an input that takes longer is a
# hang, and a hang is a finding, as a crash or a leak is. Targets run N at a time (default: the
# cores). Findings (crash-*, timeout-*, leak-*, oom-*) are kept under $IBVR_FUZZ_DIR/artifacts/NAME;
# the summary names them and the script exits 1 when there is any. New inputs found go to
# $IBVR_FUZZ_DIR/corpus-NAME, never into the committed seed corpus.
# The table it prints (target, seconds, executions, corpus size, findings) is what SECURITY.md quotes.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root"

per_target=""
hours=""
jobs=$(nproc)
only=""
while [ $# -gt 0 ]; do
  case "$1" in
    --per-target) per_target=$2; shift 2 ;;
    --jobs) jobs=$2; shift 2 ;;
    --targets) only=$2; shift 2 ;;
    -h|--help) sed -n '2,14p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) hours=$1; shift ;;
  esac
done

# name:seed-dir[,seed-dir...]; the seeds are read, never written.
TARGETS=(
  asset:tests/corpus/asset
  views_json:tests/corpus/rayslices/views_json
  png:tests/corpus/rayslices/png
  volume_header:tests/corpus/nrrd,tests/corpus/mhd,tests/corpus/nifti
  tf:tests/corpus/tf
  mesh:tests/corpus/mesh
  depth_png:tests/corpus/depth_png
  asset_metadata:tests/corpus/metadata
  progress_record:tests/corpus/progress
  part:tests/corpus/part
  zarr:tests/corpus/zarr
  vti:tests/corpus/vti
  dicom:tests/corpus/dicom
)
if [ -n "$only" ]; then
  sel=()
  for t in "${TARGETS[@]}"; do
    for o in $only; do [ "${t%%:*}" = "$o" ] && sel+=("$t"); done
  done
  TARGETS=("${sel[@]}")
fi
n=${#TARGETS[@]}
if [ -n "$per_target" ]; then
  seconds=$per_target
elif [ -n "$hours" ]; then
  seconds=$(python3 -c "import sys; print(max(10, int(float(sys.argv[1]) * 3600 / int(sys.argv[2]))))" "$hours" "$n")
else
  echo "usage: scripts/fuzz.sh HOURS | --per-target SECONDS [--jobs N] [--targets \"a b\"]" >&2
  exit 2
fi
timeout_s=${IBVR_FUZZ_TIMEOUT:-5}
work=${IBVR_FUZZ_DIR:-$root/build-fuzz}
mkdir -p "$work"

CC=clang CXX=clang++ cmake -S "$root" -B "$work/build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DIBVR_BUILD_FUZZERS=ON -DIBVR_BUILD_BAKER=OFF -DIBVR_BUILD_RUNTIME=OFF -DIBVR_BUILD_SAMPLES=OFF \
  -DIBVR_BUILD_TESTS=OFF -DIBVR_BUILD_BENCH=OFF >/dev/null
cmake --build "$work/build" -j "$(nproc)"

echo "fuzz: $n targets, ${seconds}s each, ${timeout_s}s per input, $jobs at a time (work in $work)"
run_one() {
  local t=$1 name=${1%%:*} seeds c
  local corpus=$work/corpus-$name artifacts=$work/artifacts/$name log=$work/fuzz_$name.log
  mkdir -p "$corpus" "$artifacts"
  local dirs=("$corpus")
  IFS=, read -r -a seeds <<<"${t#*:}"
  for c in "${seeds[@]}"; do dirs+=("$root/$c"); done
  # A target stops at its first finding (crash, hang, leak, out of memory) and writes it to the
  # artifact directory; the summary below counts it.
  local rc=0
  # The DICOM reader runs GDCM in a child process with its address space capped, but not under
  # AddressSanitizer (its shadow memory needs the whole space): there GDCM may allocate, and
  # zero-fill, a 32-bit value length (4 GiB) for a hostile file before it fails
  # (tests/corpus/dicom_gdcm_findings/README.md), which takes 9-10 s on a quiet machine and passed
  # 20 s once while another sanitizer build ran beside it. That known GDCM behaviour is allowed for
  # the DICOM target (memory, and 40 s per input), so that its runs look for everything else.
  local rss=2048 t=$timeout_s
  [ "$name" = dicom ] && rss=4608 t=$((timeout_s > 40 ? timeout_s : 40))
  # (libFuzzer notes an input over 10 s as a slow unit; that is what the dicom target allows.)
  # Leaks inside system libraries (GDCM) are suppressed as in the sanitizer test build (tests/lsan.supp).
  LSAN_OPTIONS="suppressions=$root/tests/lsan.supp${LSAN_OPTIONS:+:$LSAN_OPTIONS}" \
  "$work/build/fuzz/fuzz_$name" -max_total_time="$seconds" -timeout="$t" -rss_limit_mb="$rss" \
    -print_final_stats=1 -artifact_prefix="$artifacts/" "${dirs[@]}" >"$log" 2>&1 || rc=$?
  echo "$rc" >"$work/fuzz_$name.rc"
}
pids=()
for t in "${TARGETS[@]}"; do
  run_one "$t" &
  pids+=($!)
  while [ "$(jobs -rp | wc -l)" -ge "$jobs" ]; do sleep 1; done
done
wait

status=0
printf '\n| target | seconds | executions | corpus | findings |\n|---|---|---|---|---|\n'
for t in "${TARGETS[@]}"; do
  name=${t%%:*}
  log=$work/fuzz_$name.log
  execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
  [ -n "$execs" ] || execs=$(grep -oE '^#[0-9]+' "$log" | tail -1 | tr -d '#')
  files=$(find "$work/corpus-$name" -type f | wc -l)
  # Findings are what libFuzzer stops on (crash-, timeout-, leak-, oom-); a slow-unit- file is its
  # note of an input slower than -report_slow_units that still finished (exit 0), listed, not failed.
  found=$(find "$work/artifacts/$name" -type f ! -name 'slow-unit-*' | wc -l)
  slow=$(find "$work/artifacts/$name" -type f -name 'slow-unit-*' | wc -l)
  [ "$slow" -gt 0 ] && echo "fuzz_$name: $slow slow input(s) noted (finished within the per-input limit): $work/artifacts/$name" >&2
  rc=$(cat "$work/fuzz_$name.rc")
  printf '| fuzz_%s | %s | %s | %s | %s |\n' "$name" "$seconds" "${execs:-?}" "$files" "$found"
  if [ "$found" -gt 0 ] || [ "$rc" != 0 ]; then
    status=1
    echo "fuzz_$name: exit $rc, findings in $work/artifacts/$name:" >&2
    find "$work/artifacts/$name" -type f ! -name 'slow-unit-*' >&2
    grep -E "ERROR|timeout|Timeout|SUMMARY" "$log" | head -20 >&2 || true
  fi
done
exit $status
