#!/usr/bin/env bash
# tests/web/run.sh BUILD_DIR SITE_DIR [ASSET.olf]: the web viewer's browser tests. Serves SITE_DIR
# (built by scripts/web.sh) with samples/web/serve.py twice on 127.0.0.1, with and without range
# support, drives Chromium headless (tests/web/web_test.mjs, playwright-core from npm, installed
# into BUILD_DIR/web-node), and checks:
#   - the canvas at a camera between key views matches ibvr-render's image of that camera (BUILD_DIR's)
#     to >= 40 dB PSNR, with range requests and from a server that ignores them;
#   - with ranges, the page is `ibvr: ready` having fetched less than the whole asset;
#   - a truncated asset and a missing one give `ibvr: error` and a message naming the problem, a
#     damaged key views (every third) a message naming their sections and checksums, the rest drawn;
#   - samples/web/embed.html (the module from an ArrayBuffer, a second viewer opened and disposed)
#     draws the same image;
#   - filter=cubic matches ibvr-render --filter cubic (>= 40 dB, and closer than the bilinear
#     image), and an unknown filter is `ibvr: error` naming the parameter;
#   - at an eye midway between four key views, views-per-vertex=3 matches ibvr-render
#     --views-per-vertex 3 and no parameter matches --views-per-vertex 4, the default (each >= 40 dB,
#     and at least 1 dB closer than the other blend's image), and views-per-vertex=5 is
#     `ibvr: error` naming the parameter;
#   - far away in a small canvas, where the key views are minified (the footprint programs), the
#     canvas matches ibvr-render's image of that camera (>= 40 dB);
#   - the demo volume baked with fitted key views (--supersample 2 --downsample fit: signed texels,
#     RGBA8_SNORM in WebGL2) matches ibvr-render's image of it (>= 40 dB);
#   - the npm package holds the module, its types and the runtime, under 500 KiB gzipped;
#   - no page errors, no hangs (each page gets 120 s).
# Without ASSET it bakes the demo volume (generated) small: 36 views of 128^2.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../.." && pwd)
build=$(cd "$1" && pwd) site=$(cd "$2" && pwd)
work=$build/web-test
rm -rf "$work"
mkdir -p "$work/site"
node_dir=$build/web-node
if [ ! -d "$node_dir/node_modules/playwright-core" ]; then
  mkdir -p "$node_dir"
  (cd "$node_dir" && npm install --silent --no-audit --no-fund playwright-core@1 >/dev/null)
fi
bake=$build/baker/ibvr-bake render=$build/samples/render/ibvr-render
asset=${3:-}
"$bake" demo-volume --size 96 -o "$work/demo.nrrd" >"$work/bake.log" 2>&1 || { cat "$work/bake.log" >&2; exit 1; }
"$bake" bake "$work/demo.nrrd" --tf demo --views rings:3:12 --size 128x128 --supersample 2 --downsample fit \
  -o "$work/fitted.olf" >"$work/bake_fitted.log" 2>&1 || { cat "$work/bake_fitted.log" >&2; exit 1; }
if [ -z "$asset" ]; then
  "$bake" bake "$work/demo.nrrd" --tf demo --views rings:3:12 --size 128x128 -o "$work/demo.olf" >"$work/bake.log" 2>&1 ||
    { cat "$work/bake.log" >&2; exit 1; }
  asset=$work/demo.olf
fi
cp "$site"/* "$work/site/"
cp "$asset" "$work/site/asset.olf"
cp "$work/fitted.olf" "$work/site/fitted.olf"
size=$(stat -c %s "$asset")
head -c $((size * 2 / 3)) "$asset" > "$work/site/truncated.olf"
# Damage a byte in the middle of every third key view's frame (after the 256 bytes the open reads
# of view 0), so that the first frame wants some of them whatever the camera.
/usr/bin/python3 - "$asset" "$work/site/damaged.olf" <<'PY'
import struct, sys
b = bytearray(open(sys.argv[1], "rb").read())
count = struct.unpack_from("<I", b, 24)[0]
for i in range(count):
    e = 64 + i * 64
    kind, offset, stored = b[e:e + 4], struct.unpack_from("<Q", b, e + 8)[0], struct.unpack_from("<Q", b, e + 16)[0]
    if kind == b"KVEW" and struct.unpack_from("<I", b, e + 40)[0] % 3 == 0:  # the entry's index field
        b[offset + max(300, stored // 2)] ^= 0x5A
open(sys.argv[2], "wb").write(b)
PY
pids=()
cleanup() { for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done; }
trap cleanup EXIT
/usr/bin/python3 "$root/samples/web/serve.py" "$work/site" --port 0 --port-file "$work/port" 2>"$work/server.log" &
pids+=($!)
/usr/bin/python3 "$root/samples/web/serve.py" "$work/site" --port 0 --port-file "$work/port_noranges" --no-ranges \
  2>"$work/server_noranges.log" &
pids+=($!)
for f in port port_noranges; do
  for _ in $(seq 100); do [ -s "$work/$f" ] && break; sleep 0.1; done
  [ -s "$work/$f" ] || { echo "web test: the server did not start" >&2; exit 1; }
done
# A camera between the demo bake's key views (its rings are 12 degrees apart), at its scale (the
# demo volume spans [-100, 100]^3 mm); IBVR_WEB_EYE overrides it for other assets.
eye=${IBVR_WEB_EYE:-180,-200,90} at=${IBVR_WEB_AT:-0,0,0} up=${IBVR_WEB_UP:-0,0,1}
query="asset=asset.olf&size=256x256&eye=$eye&at=$at&up=$up&fov=30&background=0.1,0.2,0.3"
# Midway between four key views of the demo bake (azimuths 0 and 12 degrees, elevations -12 and 0),
# at half their distance: there the 3-view and 4-view blends differ most (44 dB apart).
eye4=${IBVR_WEB_EYE4:-${IBVR_WEB_EYE:-34.8,-331,-35}}
query4="asset=asset.olf&size=256x256&eye=$eye4&at=$at&up=$up&fov=30&background=0.1,0.2,0.3"
# Three times as far in a 96x96 canvas: a pixel covers 1.7 key texels, so both draw with the
# footprint filter (IBVR_WEB_EYE_FAR overrides the eye).
eye_far=${IBVR_WEB_EYE_FAR:-540,-600,270}
query_far="asset=asset.olf&size=96x96&eye=$eye_far&at=$at&up=$up&fov=30&background=0.1,0.2,0.3"
"$render" "$asset" --eye "$eye_far" --at "$at" --up "$up" --fov 30 --size 96x96 --over 0.1,0.2,0.3 -o "$work/ref_far.png" >/dev/null
# The fitted demo asset at the demo's camera between key views.
query_fitted="asset=fitted.olf&size=256x256&eye=180,-200,90&at=0,0,0&up=0,0,1&fov=30&background=0.1,0.2,0.3"
"$render" "$work/fitted.olf" --eye 180,-200,90 --at 0,0,0 --up 0,0,1 --fov 30 --size 256x256 --over 0.1,0.2,0.3 \
  -o "$work/ref_fitted.png" >/dev/null
for k in 3 4; do
  "$render" "$asset" --eye "$eye4" --at "$at" --up "$up" --fov 30 --size 256x256 --over 0.1,0.2,0.3 \
    --views-per-vertex $k -o "$work/ref_k$k.png" >/dev/null
done
"$render" "$asset" --eye "$eye" --at "$at" --up "$up" --fov 30 --size 256x256 --over 0.1,0.2,0.3 -o "$work/ref.png" >/dev/null
"$render" "$asset" --eye "$eye" --at "$at" --up "$up" --fov 30 --size 256x256 --over 0.1,0.2,0.3 --filter cubic \
  -o "$work/ref_cubic.png" >/dev/null
cp "$here/web_test.mjs" "$node_dir/"  # ES modules resolve packages beside the script, not by NODE_PATH
timeout 900 node "$node_dir/web_test.mjs" "$work" "$(cat "$work/port")" \
  "$(cat "$work/port_noranges")" "$query" "$query4" "$query_far" "$query_fitted" ${IBVR_WEB_FPS_QUERY:+"$IBVR_WEB_FPS_QUERY"}
/usr/bin/python3 - "$work" "$size" "$site" <<'PY'
import json, math, sys
import numpy as np
from PIL import Image
work, size = sys.argv[1], int(sys.argv[2])
r = json.load(open(f"{work}/results.json"))
ref = np.asarray(Image.open(f"{work}/ref.png").convert("RGB")).astype(float)
ref_cubic = np.asarray(Image.open(f"{work}/ref_cubic.png").convert("RGB")).astype(float)
bad = []
def psnr(name, against=ref):
    a = np.asarray(Image.open(f"{work}/{name}.png").convert("RGB")).astype(float)
    if a.shape != against.shape:
        return -1
    mse = ((a - against) ** 2).mean()
    return 99.0 if mse == 0 else 10 * math.log10(255 ** 2 / mse)
for name, case in r.items():
    if case["errors"] and name not in ("bad_filter", "bad_views"):  # a bad parameter throws after showing its error
        bad.append(f"{name}: page errors {case['errors']}")
    if case["timedOut"]:
        bad.append(f"{name}: no 'ibvr: ready' or 'ibvr: error' within 120 s")
for name in ("ranges", "no_ranges", "embed"):
    c = r[name]
    if c["title"] != "ibvr: ready":
        bad.append(f"{name}: title {c['title']!r}, message {c['message']!r}")
        continue
    p = psnr(name)
    if c["viewer"]:
        v = c["viewer"]
        print(f"web test: {name}: first image in {v['firstImageMs']:.0f} ms ({v['firstImageBytes']} bytes), ready in "
              f"{v['readyMs']:.0f} ms, {v['readyBytes']} of {size} bytes fetched by then; PSNR against ibvr-render {p:.2f} dB")
    else:
        print(f"web test: {name} (ibvr-web.mjs from an ArrayBuffer, a second viewer disposed): PSNR against ibvr-render {p:.2f} dB")
    if p < 40:
        bad.append(f"{name}: PSNR {p:.2f} dB < 40 against ibvr-render")
# filter=cubic: ibvr-render --filter cubic's image, closer to it than to the bilinear one; a filter
# the page does not know is an error.
c = r["cubic"]
if c["title"] != "ibvr: ready":
    bad.append(f"cubic: title {c['title']!r}, message {c['message']!r}")
else:
    pc, pl = psnr("cubic", ref_cubic), psnr("cubic", ref)
    print(f"web test: cubic: PSNR against ibvr-render --filter cubic {pc:.2f} dB, against bilinear {pl:.2f} dB")
    if pc < 40 or pc <= pl:
        bad.append(f"cubic: PSNR {pc:.2f} dB against ibvr-render --filter cubic (want >= 40 and above {pl:.2f})")
c = r["bad_filter"]
if c["title"] != "ibvr: error" or "filter" not in c["message"]:
    bad.append(f"bad_filter: title {c['title']!r}, message {c['message']!r} (want 'ibvr: error' naming filter)")
# At the 4-view eye: views-per-vertex=3 draws ibvr-render --views-per-vertex 3's image and no
# parameter the default 4-view one, each clearly closer to its own than to the other (a page that
# ignored the parameter, or had a default of its own, would draw the other blend); 5 is an error.
ref_k3 = np.asarray(Image.open(f"{work}/ref_k3.png").convert("RGB")).astype(float)
ref_k4 = np.asarray(Image.open(f"{work}/ref_k4.png").convert("RGB")).astype(float)
for name, own, other, k, j in (("views3", ref_k3, ref_k4, 3, 4), ("views_default", ref_k4, ref_k3, 4, 3)):
    c = r[name]
    if c["title"] != "ibvr: ready":
        bad.append(f"{name}: title {c['title']!r}, message {c['message']!r}")
        continue
    p_own, p_other = psnr(name, own), psnr(name, other)
    print(f"web test: {name}: PSNR against ibvr-render --views-per-vertex {k} {p_own:.2f} dB, against {j} views {p_other:.2f} dB")
    if p_own < 40 or p_own < p_other + 1:
        bad.append(f"{name}: PSNR {p_own:.2f} dB against ibvr-render --views-per-vertex {k} (want >= 40 and >= {p_other + 1:.2f})")
# A case drawn at its own camera against ibvr-render's image of it there (>= 40 dB).
def check_against_render(name, ref_png, what):
    c = r[name]
    if c["title"] != "ibvr: ready":
        bad.append(f"{name}: title {c['title']!r}, message {c['message']!r}")
        return
    p = psnr(name, np.asarray(Image.open(f"{work}/{ref_png}").convert("RGB")).astype(float))
    print(f"web test: {what}: PSNR against ibvr-render {p:.2f} dB")
    if p < 40:
        bad.append(f"{name}: PSNR {p:.2f} dB < 40 against ibvr-render")
check_against_render("minified", "ref_far.png", "minified (96x96, 1.7 key texels per pixel)")
check_against_render("fitted", "ref_fitted.png", "fitted key views (signed texels)")
c = r["bad_views"]
if c["title"] != "ibvr: error" or "views-per-vertex" not in c["message"]:
    bad.append(f"bad_views: title {c['title']!r}, message {c['message']!r} (want 'ibvr: error' naming views-per-vertex)")
if r["ranges"]["viewer"] and r["ranges"]["viewer"]["readyBytes"] is not None and r["ranges"]["viewer"]["readyBytes"] >= size:
    bad.append("ranges: the whole asset was fetched before the first frame")
for name, needle in (("truncated", "truncated"), ("missing", "404")):
    c = r[name]
    if c["title"] != "ibvr: error" or needle not in c["message"]:
        bad.append(f"{name}: title {c['title']!r}, message {c['message']!r} (want 'ibvr: error' and {needle!r})")
    else:
        print(f"web test: {name}: {c['message'].strip()}")
c = r["damaged"]
if c["title"] != "ibvr: ready" or "checksum" not in c["message"] or "section 'key_view[" not in c["message"]:
    bad.append(f"damaged: title {c['title']!r}, message {c['message']!r} (want the rest drawn and the views' checksums named)")
else:
    print(f"web test: damaged: {c['message'].strip()}")
if "fps" in r and "msPerFrame" in r["fps"]:
    print(f"web test: fps case: {1000 / r['fps']['msPerFrame']:.1f} frames/s ({r['fps']['msPerFrame']:.1f} ms), "
          f"first complete frame {r['fps']['viewer']['readyMs']:.0f} ms, {r['fps']['viewer']['readyBytes']} bytes")
# The npm package: the module, its types and the runtime; the runtime under 500 KiB gzipped.
import glob, gzip, tarfile
site = sys.argv[3]
tgz = glob.glob(f"{site}/ibvr-web-*.tgz")
if not tgz:
    bad.append("no npm package (ibvr-web-*.tgz) in the site")
else:
    names = set(tarfile.open(tgz[0]).getnames())
    for want in ("package/package.json", "package/ibvr-web.mjs", "package/ibvr-web.d.ts", "package/ibvr.js",
                 "package/ibvr.wasm"):
        if want not in names:
            bad.append(f"{tgz[0]}: no {want}")
gz = sum(len(gzip.compress(open(f"{site}/{f}", "rb").read(), 9)) for f in ("ibvr.js", "ibvr.wasm"))
print(f"web test: ibvr.js + ibvr.wasm {gz / 1024:.0f} KiB gzipped")
if gz > 500 * 1024:
    bad.append(f"ibvr.js + ibvr.wasm are {gz / 1024:.0f} KiB gzipped, over 500")
if bad:
    print("web test: FAILED\n  " + "\n  ".join(bad), file=sys.stderr)
    sys.exit(1)
print("web test: passed")
PY
