#!/usr/bin/env bash
# scripts/test.sh: installs what ibvr needs, builds it with warnings as errors and runs the whole
# test suite with ctest (after checking that every source is clang-formatted, scripts/format.sh),
# then (each stage can be turned off):
#   - builds samples/embed and samples/headless against a fresh `cmake --install` tree, static and
#     shared (find_package(ibvr), and cc with pkg-config alone), and runs the headless C host: its
#     key-view images must equal ibvr-render's;
#   - IBVR_TEST_WEB=1 (default; 0 turns it off): the web viewer (scripts/web.sh) in Chromium
#     headless, tests/web/run.sh: the canvas against ibvr-render, range-free, truncated, damaged;
#   - IBVR_TEST_SANITIZE=1 (default; 0 turns it off): a clang build with AddressSanitizer +
#     UndefinedBehaviorSanitizer (-DIBVR_SANITIZE=ON, samples included) and the whole suite again
#     under it, LeakSanitizer on, with the real volumes; any report fails the stage;
#   - IBVR_TEST_FUZZ_SECONDS=30 (default): each libFuzzer target (clang; the formats readers and the
#     baker's volume, transfer-function and mesh readers) for that long on its seed corpus, through
#     scripts/fuzz.sh: any input taking over 5 s is a hang and fails the stage, as a crash does.
# Fails on any failure. Real volumes come from $IBVR_DATA (default ../shared/data beside the clone).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root"
bash scripts/deps.sh
if [ -z "${IBVR_DATA:-}" ] && [ -d "$root/../shared/data" ]; then
  IBVR_DATA=$(cd "$root/../shared/data" && pwd)
  export IBVR_DATA
fi
echo "test: IBVR_DATA=${IBVR_DATA:-<unset: tests on shared volumes are skipped>}"
jobs=$(nproc)
stage() { echo; echo "=== test: $* ($(date +%T))"; }
# quiet CMD...: runs CMD with its output kept aside, shown (with the command) only if it fails.
quiet() {
  local log rc=0
  log=$(mktemp)
  "$@" >"$log" 2>&1 || rc=$?
  if [ "$rc" != 0 ]; then
    cat "$log" >&2
    echo "test.sh: failed ($rc): $*" >&2
  fi
  rm -f "$log"
  return "$rc"
}

stage "format (.clang-format)"
bash scripts/format.sh --check

stage "build (Release, -Werror)"
build=${IBVR_TEST_BUILD_DIR:-$root/build-test}
bash scripts/build.sh "$build" -DIBVR_WERROR=ON -DIBVR_BUILD_BENCH=ON

stage "ctest"
(cd "$build" && ctest --output-on-failure -j "$jobs" --timeout 900)
# The GL tests must carry the label `gl` (issue 5; README "Single suites"): fail if none does.
gl_tests=$(cd "$build" && ctest -N -L gl | sed -n 's/^Total Tests: //p')
[ "${gl_tests:-0}" -gt 0 ] || { echo "test.sh: ctest -L gl selects no tests (labels lost)" >&2; exit 1; }
echo "ctest -L gl: $gl_tests GL tests labelled"

stage "install + samples/embed against the installed tree"
prefix=$build/install-check
rm -rf "$prefix" "$build/embed-check"
quiet cmake --install "$build" --prefix "$prefix"
# The installed ibvr-bake finds its DICOM module (GDCM, loaded on first use) in the installed tree.
printf 'ref 1\n0 0 0 0 0\n255 1 1 1 0.5\n' > "$build/install-dicom-tf.txt"
quiet "$prefix/bin/ibvr-bake" truth tests/corpus/dicom/ok_multiframe_rle.dcm --tf "$build/install-dicom-tf.txt" \
  --eye 250,-500,150 --at 0,0,0 --up 0,0,1 --fov 40 --size 64x48 -o "$build/install-dicom.png"
echo "installed ibvr-bake read DICOM through $(cd "$prefix" && ls lib*/ibvr/libibvr_dicom.so)"
quiet cmake -S samples/embed -B "$build/embed-check" -G Ninja -DCMAKE_PREFIX_PATH="$prefix"
quiet cmake --build "$build/embed-check"
echo "embed sample built against $prefix (find_package)"
# find_package(ibvr) without zstd's CMake config: the package config falls back to pkg-config.
rm -rf "$build/embed-check-nozstdcfg"
quiet cmake -S samples/embed -B "$build/embed-check-nozstdcfg" -G Ninja -DCMAKE_PREFIX_PATH="$prefix" \
  -DCMAKE_DISABLE_FIND_PACKAGE_zstd=TRUE
quiet cmake --build "$build/embed-check-nozstdcfg"
echo "embed sample built against $prefix (find_package, zstd through pkg-config)"
# The same C host through pkg-config alone: relocatable paths, and a C link of the static C++ libs.
pc_prefix=$(PKG_CONFIG_PATH="$prefix/lib/pkgconfig" pkg-config --variable=prefix ibvr-runtime)
[ "$(readlink -f "$pc_prefix")" = "$(readlink -f "$prefix")" ] ||
  { echo "test.sh: ibvr-runtime.pc points at $pc_prefix, not the install prefix $prefix" >&2; exit 1; }
# shellcheck disable=SC2046
cc -std=c11 -Wall -Werror samples/embed/embed.c -o "$build/embed-check/ibvr-embed-pc" \
  $(PKG_CONFIG_PATH="$prefix/lib/pkgconfig" pkg-config --cflags --libs ibvr-runtime glfw3) -lm
echo "embed sample built with cc and pkg-config against $prefix"
# The plain C host without a window, with nothing but pkg-config and EGL (the README's command),
# and through find_package; each renders key views whose pixels must equal ibvr-render's
# (tests/cli/test_c_host.cpp, run against these builds through IBVR_C_HOST).
# shellcheck disable=SC2046
cc -std=c11 -Wall -Wextra -Werror samples/headless/headless.c -o "$build/host-static-c" \
  $(PKG_CONFIG_PATH="$prefix/lib/pkgconfig" pkg-config --cflags --libs ibvr-runtime) -lEGL
rm -rf "$build/headless-check"
quiet cmake -S samples/headless -B "$build/headless-check" -G Ninja -DCMAKE_PREFIX_PATH="$prefix"
quiet cmake --build "$build/headless-check"
for h in "$build/host-static-c" "$build/headless-check/ibvr-headless"; do
  (cd "$build" && IBVR_C_HOST="$h" ./tests/ibvr_cli_tests --gtest_filter='CHost.*' --gtest_brief=1)
done
echo "C host (static; cc + pkg-config, find_package) ran against $prefix: its images equal ibvr-render's"

stage "shared runtime (IBVR_SHARED): only the C API exported; C and C++ hosts against its install"
shared=$build-shared
sprefix=$build/install-shared
rm -rf "$sprefix" "$build/embed-shared"
quiet cmake -S . -B "$shared" -G Ninja -DCMAKE_BUILD_TYPE=Release -DIBVR_SHARED=ON -DIBVR_WERROR=ON \
  -DIBVR_BUILD_BAKER=OFF -DIBVR_BUILD_SAMPLES=OFF -DIBVR_BUILD_TESTS=OFF -DIBVR_BUILD_BENCH=OFF
quiet cmake --build "$shared" -j "$jobs"
quiet cmake --install "$shared" --prefix "$sprefix"
so=$(readlink -f "$sprefix/lib/libibvr_runtime.so")
soname=$(readelf -d "$so" | sed -n 's/.*SONAME.*\[\(.*\)\]/\1/p')
[[ "$soname" == libibvr_runtime.so.* ]] || { echo "test.sh: $so: no versioned soname ($soname)" >&2; exit 1; }
leaked=$(nm -D --defined-only "$so" | awk '$3 != "" && $3 !~ /^ibvr_/ && $3 !~ /^IBVR_/ {print $3}' | head -5)
[ -z "$leaked" ] || { echo "test.sh: $so exports more than the ibvr_ API: $leaked" >&2; exit 1; }
echo "$so: soname $soname, exports $(nm -D --defined-only "$so" | grep -c ' ibvr_') ibvr_ functions and nothing else"
spc="$sprefix/lib/pkgconfig"
# shellcheck disable=SC2046
cc -std=c11 -Wall -Werror samples/embed/embed.c -o "$build/embed-shared-c" \
  $(PKG_CONFIG_PATH="$spc" pkg-config --cflags --libs ibvr-runtime glfw3 glesv2) -lm
printf '#include <ibvr/ibvr.hpp>\nint main() { return ibvr_version() == IBVR_VERSION ? 0 : 1; }\n' > "$build/host.cpp"
# shellcheck disable=SC2046
c++ -std=c++17 -Wall -Werror "$build/host.cpp" -o "$build/host-shared-cpp" \
  $(PKG_CONFIG_PATH="$spc" pkg-config --cflags --libs ibvr-runtime)
LD_LIBRARY_PATH="$sprefix/lib" "$build/host-shared-cpp"
quiet cmake -S samples/embed -B "$build/embed-shared" -G Ninja -DCMAKE_PREFIX_PATH="$sprefix"
quiet cmake --build "$build/embed-shared"
# shellcheck disable=SC2046
cc -std=c11 -Wall -Wextra -Werror samples/headless/headless.c -o "$build/host-shared-c" \
  $(PKG_CONFIG_PATH="$spc" pkg-config --cflags --libs ibvr-runtime) -lEGL
[ -n "$(readelf -d "$build/host-shared-c" | grep 'NEEDED.*libibvr_runtime.so')" ] ||
  { echo "test.sh: $build/host-shared-c does not link the shared runtime" >&2; exit 1; }
rm -rf "$build/headless-shared"
quiet cmake -S samples/headless -B "$build/headless-shared" -G Ninja -DCMAKE_PREFIX_PATH="$sprefix"
quiet cmake --build "$build/headless-shared"
for h in "$build/host-shared-c" "$build/headless-shared/ibvr-headless"; do
  (cd "$build" && LD_LIBRARY_PATH="$sprefix/lib" IBVR_C_HOST="$h" ./tests/ibvr_cli_tests --gtest_filter='CHost.*' \
    --gtest_brief=1)
done
echo "C hosts (pkg-config, find_package; headless ones run, images equal ibvr-render's) and C++ host (ibvr.hpp, run)"
echo "built against the shared runtime"

if [ "${IBVR_TEST_WEB:-1}" != 0 ]; then
  stage "web viewer: the runtime built with Emscripten for WebGL2, in Chromium headless (SwiftShader)"
  # scripts/web.sh installs Emscripten and zstd's source package (Debian); Chromium from Debian and
  # playwright-core from npm drive the page. No browser or toolchain is downloaded by a tool.
  for tool in chromium:chromium node:nodejs npm:npm; do
    command -v "${tool%%:*}" >/dev/null ||
      { [ "$(id -u)" = 0 ] && DEBIAN_FRONTEND=noninteractive quiet apt-get install -y -qq "${tool#*:}"; }
  done
  quiet bash scripts/web.sh "$build/web-site"
  bash tests/web/run.sh "$build" "$build/web-site"
fi

if [ "${IBVR_TEST_SANITIZE:-1}" != 0 ]; then
  stage "sanitizer build (clang, ASan + UBSan + LSan) and ctest"
  asan=$root/build-test-asan
  # clang, as for the fuzzers below; -O1 and line tables only (CMakeLists.txt, IBVR_SANITIZE).
  # Samples stay on: the CLI tests run ibvr-render and ibvr-view, so they are checked too.
  CC=clang CXX=clang++ bash scripts/build.sh "$asan" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DIBVR_SANITIZE=ON \
    -DIBVR_WERROR=ON -DIBVR_BUILD_BENCH=OFF
  # The options reach the tools the CLI tests start, so a report in ibvr-bake fails its test too.
  # intercept_tls_get_addr=0: up to LLVM 16 (Debian 12 has clang 14) the sanitizers' __tls_get_addr
  # interceptor takes a dynamic TLS block whose start lies 16 bytes past a page boundary for one
  # with a pre-2.25 glibc header and reads the two words before it as that block's bounds; since
  # glibc 2.25 there is no such header (google/sanitizers #1353 and others; Mudlet#9930 found the
  # cause). Here LeakSanitizer's exit check crashed in its thread suspension, only in GL tests
  # (Mesa's drivers are dlopen'd), after they had passed: "Tracer caught signal 11 ... LeakSanitizer
  # has encountered a fatal error". Under ctest GlTest.NoFringeAtSilhouettesOverAWhiteBackground
  # crashed 5 of 5 times, 0 of 5 with the option. The whole suite passes with the option and
  # LeakSanitizer on, and reports no new leak.
  tls=intercept_tls_get_addr=0
  (cd "$asan" && \
    ASAN_OPTIONS=detect_leaks=1:abort_on_error=0:$tls \
    LSAN_OPTIONS=suppressions=$root/tests/lsan.supp:print_suppressions=0:$tls \
    UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
    ctest --output-on-failure -j "$jobs" --timeout 1800)
fi

fuzz_seconds=${IBVR_TEST_FUZZ_SECONDS:-30}
if [ "$fuzz_seconds" != 0 ]; then
  stage "fuzzers (${fuzz_seconds}s each, 5 s per input: a hang fails the stage)"
  IBVR_FUZZ_DIR=$root/build-test-fuzz bash scripts/fuzz.sh --per-target "$fuzz_seconds"
fi
echo
echo "test: all stages passed"
