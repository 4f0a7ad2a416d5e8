#!/usr/bin/env bash
# scripts/test.sh: installs what ibvr needs, builds it with warnings as errors, and runs the whole
# test suite with ctest. Fails on any failure. Real volumes come from $IBVR_DATA (default
# ../shared/data beside the clone, when present).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root"
bash scripts/deps.sh
if [ -z "${IBVR_DATA:-}" ] && [ -d "$root/../shared/data" ]; then
  export IBVR_DATA=$(cd "$root/../shared/data" && pwd)
fi
echo "test: IBVR_DATA=${IBVR_DATA:-<unset: tests on shared volumes are skipped>}"
build=${IBVR_TEST_BUILD_DIR:-$root/build-test}
bash scripts/build.sh "$build" -DIBVR_WERROR=ON -DIBVR_BUILD_BENCH=ON
cd "$build"
ctest --output-on-failure -j "$(nproc)" --timeout 900
