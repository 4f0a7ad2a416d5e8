#!/usr/bin/env bash
# bench/bench_mpi.sh [BUILD_DIR] [OUT_DIR]: the distributed bake side by side (issue 18): one process
# with --threads 1 against `mpirun -np 2 ... --threads 1` (shared memory), the same over TCP
# (--mca btl tcp,self, the transport between machines) and 3 ranks on this machine's cores, on the
# shared bonsai with `--views sphere:96 --slices 20 --size 256x256`. Prints wall seconds, the speed-up
# against the faster one-process run (pinned to each core in turn) and whether the bytes are
# identical (cmp), then what Open MPI's start-up alone costs (a no-op MPI program). Run on a quiet
# machine; not in CI (a few minutes on 2 cores). Needs IBVR_DATA and an ibvr-bake built with MPI.
set -euo pipefail
build=${1:-build}
out=${2:-$(mktemp -d /tmp/ibvr-mpi.XXXXXX)}
bake=$(readlink -f "$build/baker/ibvr-bake")
vol=${IBVR_DATA:?set IBVR_DATA}/volumes/ct_bonsai_256x256x256_uint8.nrrd
args="--views sphere:96 --slices 20 --size 256x256 --threads 1"
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
mkdir -p "$out"
now() { date +%s.%N; }
run() {  # name, command...
  local name=$1; shift
  local t0; t0=$(now)
  "$@" >"$out/$name.log" 2>&1
  awk -v n="$name" -v a="$t0" -v b="$(now)" 'BEGIN {printf "%s %.2f\n", n, b - a}'
}
# The one-process run on each core in turn (taskset), and the speed-ups against the faster of them:
# the two vCPUs of a cloud machine need not be equally fast (this workplace's differ by ~30 %), and
# an unpinned run lands on either.
cpus=$(nproc)
{
  for ((c = 0; c < cpus && c < 2; ++c)); do
    run "one_cpu$c" taskset -c "$c" "$bake" bake "$vol" $args -o "$out/one.olf"
  done
  run np2 mpirun --oversubscribe -np 2 "$bake" bake "$vol" $args -o "$out/np2.olf"
  run np2_tcp mpirun --oversubscribe --mca btl tcp,self -np 2 "$bake" bake "$vol" $args -o "$out/np2_tcp.olf"
  run np3 mpirun --oversubscribe -np 3 "$bake" bake "$vol" $args -o "$out/np3.olf"
} | tee "$out/times.txt"
base=$(awk '$1 ~ /^one/ {if (b == "" || $2 < b) b = $2} END {print b}' "$out/times.txt")
printf "%-8s %9s %9s %s\n" run seconds speedup bytes
while read -r name secs; do
  same=identical
  [[ "$name" == one* ]] || cmp -s "$out/one.olf" "$out/$name.olf" || same=DIFFERENT
  printf "%-8s %9.1f %8.2fx %s\n" "$name" "$secs" "$(awk -v a="$base" -v b="$secs" 'BEGIN {print a / b}')" "$same"
done <"$out/times.txt"
# What Open MPI's start-up alone costs here (every mpirun row above pays it): a program that only
# initialises and finalises, when mpicc is there. Debian's Open MPI probes PSM/PSM2/OFI in MPI_Init
# (docs/distributed.md, "MPI start-up").
if command -v mpicc >/dev/null; then
  cat >"$out/noop.c" <<'C'
#include <mpi.h>
#include <stdio.h>
#include <time.h>
static double now(void) { struct timespec t; clock_gettime(CLOCK_MONOTONIC, &t); return t.tv_sec + 1e-9 * t.tv_nsec; }
int main(void) {
    double a = now();
    MPI_Init(NULL, NULL);
    double b = now();
    int rank = 0;
    MPI_Comm_rank(MPI_COMM_WORLD, &rank);
    MPI_Finalize();
    if (rank == 0) printf("%.3f %.3f\n", b - a, now() - b);
    return 0;
}
C
  if mpicc -O2 "$out/noop.c" -o "$out/noop" 2>"$out/noop.log"; then
    t0=$(now)
    read -r init fin < <(mpirun --oversubscribe -np 2 "$out/noop")
    printf "MPI start-up alone (mpirun -np 2 of a no-op): %.2f s wall, MPI_Init %.2f s, MPI_Finalize %.2f s\n" \
      "$(awk -v a="$t0" -v b="$(now)" 'BEGIN {print b - a}')" "$init" "$fin"
  fi
fi
echo "logs and assets in $out"
