#!/bin/sh
# formats/golden/regenerate.sh [BUILD_DIR]: rebuilds formats/golden/tiny.olf from golden_asset.h.
# Only needed when the format or golden_asset.h changes on purpose; commit the new bytes with the
# reason. BUILD_DIR is any configured ibvr build with IBVR_BUILD_TESTS=ON (default: build).
set -eu
here=$(cd "$(dirname "$0")" && pwd)
build=${1:-$here/../../build}
cmake --build "$build" --target ibvr_make_golden
"$build/formats/ibvr_make_golden" "$here"
# formats/golden/tiny_0_1.olf is the same asset as 0.1 wrote it (key-view frames compressed in one
# shot, before the writer ended their first block after the header); it is never regenerated: the
# tests check that such files still decode to the same content.
