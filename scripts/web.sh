#!/usr/bin/env bash
# scripts/web.sh OUTDIR: builds the web viewer (samples/web) into OUTDIR: index.html, viewer.js and
# the runtime compiled to WebAssembly for WebGL2 (ibvr.js + ibvr.wasm), the embeddable module
# (ibvr-web.mjs, ibvr-web.d.ts) and its npm package (ibvr-web-VERSION.tgz). Installs what it needs as
# root from Debian: Emscripten (and node-acorn, which its optimiser needs), and the source package
# of zstd, whose decompressor is compiled in (Debian's zstd 1.5.4, the version the native build
# links: no download outside Debian, no Emscripten port). Serve OUTDIR with any static server that
# answers range requests (e.g. `python3 -m http.server` does not; `samples/web/serve.py` does, as
# do nginx and Apache) and open index.html?asset=URL (the page contract: docs/cli.md, "The web viewer").
# Without root, the packages must be installed already.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
[ $# -eq 1 ] || { echo "usage: scripts/web.sh OUTDIR" >&2; exit 2; }
out=$(mkdir -p "$1" && cd "$1" && pwd)
work=${IBVR_WEB_WORK:-$root/build-web}
need=()
command -v em++ >/dev/null || need+=(emscripten)
dpkg -s node-acorn >/dev/null 2>&1 || need+=(node-acorn)
command -v dpkg-source >/dev/null || need+=(dpkg-dev)
zsrc=$work/zstd-src
if [ ${#need[@]} -gt 0 ] || [ ! -f "$zsrc/lib/zstd.h" ]; then
  [ "$(id -u)" = 0 ] || { echo "web.sh: needs root to install ${need[*]} and the zstd source package" >&2; exit 1; }
  export DEBIAN_FRONTEND=noninteractive
  if ! grep -rqs "deb-src" /etc/apt/sources.list /etc/apt/sources.list.d/; then
    # Debian 12's image lists binary packages only; the source of zstd comes from the same archive.
    printf 'Types: deb-src\nURIs: http://deb.debian.org/debian\nSuites: bookworm\nComponents: main\nSigned-By: /usr/share/keyrings/debian-archive-keyring.gpg\n' \
      > /etc/apt/sources.list.d/ibvr-deb-src.sources
  fi
  apt-get update -qq
  [ ${#need[@]} -gt 0 ] && apt-get install -y -qq "${need[@]}" >/dev/null
  if [ ! -f "$zsrc/lib/zstd.h" ]; then
    rm -rf "$work/zstd-pkg" "$zsrc"
    mkdir -p "$work/zstd-pkg"
    (cd "$work/zstd-pkg" && apt-get source -qq --download-only zstd >/dev/null 2>&1 &&
      dpkg-source -x --no-check ./*.dsc "$zsrc" >/dev/null)
  fi
fi
[ -f "$zsrc/lib/zstd.h" ] || { echo "web.sh: no zstd source in $zsrc" >&2; exit 1; }
# Debian's Emscripten runs its JS tools with the system node; Debian's node modules live here.
export NODE_PATH=/usr/share/nodejs:/usr/lib/nodejs${NODE_PATH:+:$NODE_PATH}
mkdir -p "$work/obj" "$work/glm" "$out"
ln -sfn /usr/include/glm "$work/glm/glm"  # header-only; the one host header directory the build sees
version=$(sed -n 's/^project(ibvr VERSION \([0-9.]*\).*/\1/p' "$root/CMakeLists.txt")

# zstd's decompressor (no compressor, no legacy formats, no assembly).
zflags=(-O2 -DZSTD_DISABLE_ASM -DZSTD_LEGACY_SUPPORT=0 -DZSTD_STRIP_ERROR_STRINGS=0 -I"$zsrc/lib" -I"$zsrc/lib/common")
zobjs=()
for f in common/debug.c common/entropy_common.c common/error_private.c common/fse_decompress.c \
         common/xxhash.c common/zstd_common.c decompress/huf_decompress.c decompress/zstd_ddict.c \
         decompress/zstd_decompress.c decompress/zstd_decompress_block.c; do
  o=$work/obj/zstd_$(basename "$f" .c).o
  [ "$o" -nt "$zsrc/lib/$f" ] || emcc "${zflags[@]}" -c "$zsrc/lib/$f" -o "$o"
  zobjs+=("$o")
done

# The reader and the runtime: the same sources as the native build.
cflags=(-O2 -std=c++20 -Wall -Wextra -Wno-missing-field-initializers -Werror -DNDEBUG
        "-DIBVR_VERSION_STRING=\"$version\"" -I"$root/formats/include" -I"$root/formats/src"
        -I"$root/runtime/include" -I"$root/runtime/src" -isystem "$work/glm" -isystem "$zsrc/lib")
objs=()
for f in "$root"/formats/src/{asset_reader,asset_sections,asset_layout,bytes}.cpp "$root"/runtime/src/*.cpp \
         "$root"/samples/web/web_main.cpp; do
  rel=${f#"$root"/}
  o=$work/obj/${rel//\//_}.o
  em++ "${cflags[@]}" -c "$f" -o "$o"
  objs+=("$o")
done
em++ -O2 "${objs[@]}" "${zobjs[@]}" -o "$out/ibvr.js" \
  -sMIN_WEBGL_VERSION=2 -sMAX_WEBGL_VERSION=2 -sALLOW_MEMORY_GROWTH=1 -sMODULARIZE=1 \
  -sEXPORT_NAME=createIbvr -sENVIRONMENT=web -sEXPORT_ES6=1 -sEXPORTED_RUNTIME_METHODS=UTF8ToString,stringToUTF8,lengthBytesUTF8,HEAPU8,HEAPU32,HEAPF32,HEAPF64,specialHTMLTargets \
  -sEXPORTED_FUNCTIONS=_malloc,_free -sTOTAL_STACK=1048576 --no-entry
cp "$root"/samples/web/{index.html,embed.html,viewer.js,ibvr-web.mjs,ibvr-web.d.ts} "$out/"
# The npm package (nothing is published): the module, its types, ibvr.js and ibvr.wasm.
pkg=$work/npm
rm -rf "$pkg"
mkdir -p "$pkg"
cp "$root"/samples/web/{package.json,README.md,ibvr-web.mjs,ibvr-web.d.ts} "$out/ibvr.js" "$out/ibvr.wasm" "$pkg/"
sed -i "s/\"version\": \"[0-9.]*\"/\"version\": \"$version\"/" "$pkg/package.json"
if command -v npm >/dev/null; then
  (cd "$pkg" && npm pack --silent --pack-destination "$(cd "$out" && pwd)" >/dev/null)
fi
js=$(gzip -9c "$out/ibvr.js" | wc -c) wasm=$(gzip -9c "$out/ibvr.wasm" | wc -c)
echo "web.sh: built $out (ibvr.js $(stat -c %s "$out/ibvr.js") B, ibvr.wasm $(stat -c %s "$out/ibvr.wasm") B;" \
  "gzipped together $(( (js + wasm) / 1024 )) KiB)"
