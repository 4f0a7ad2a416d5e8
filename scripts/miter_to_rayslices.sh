#!/bin/bash
# scripts/miter_to_rayslices.sh: renders ray slices with teem-miter (the seed paper's renderer)
# and writes them as an ibvr ray-slice set (formats/RAYSLICES.md), so `ibvr-bake keyviews` can use
# slices from a renderer other than ibvr's own.
#
# usage: scripts/miter_to_rayslices.sh -i VOL.nrrd -tf TF.txt -o DIR
#          (-eye X Y Z -at X Y Z -up X Y Z [-fov DEG | -ortho H] [-size W H] | -cameras FILE.json)
#          [-n K | -depths "d1 d2 ..."] [-step S] [-range LO HI] [-nt THREADS]
#   VOL      NRRD with 'space directions' + 'space origin' (teem places voxels by them; without
#            an origin it would cram the volume into a bi-unit cube, see the README in $IBVR_PEERS)
#   TF       transfer function in the peers' text format ($IBVR_PEERS/tf.py)
#   -cameras a JSON camera list (ibvr views.json, a ray-slice set, or [{eye, at, up, ...}, ...])
#   -n K     K depths per view over its box depth range: d_k = dmin + k (dmax - dmin)/K (default 8)
# Writes DIR/view_NNNN/slice_KKK.png (8-bit RGBA, straight alpha, linear) and DIR/views.json last.
# Each slice is one teem-miter render with its near plane at d_k (first sample ON the plane, step
# along the view direction, -n1 1.0: no early termination, unshaded), via the scripts in $IBVR_PEERS.
set -euo pipefail
HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
PEERS="${IBVR_PEERS:?set IBVR_PEERS to the folder of the reference renderer scripts (miter_rayslices.sh)}"
PY=/usr/bin/python3

VOL= TF= OUT= CAMS= K=8 DEPTHS= EYE= AT= UP="0 0 1" FOV=30 ORTHO= SIZE="256 256" STEP= RANGE= NT=1
while [ $# -gt 0 ]; do
  case "$1" in
    -i) VOL=$2; shift 2;;
    -tf) TF=$2; shift 2;;
    -o) OUT=$2; shift 2;;
    -cameras) CAMS=$2; shift 2;;
    -eye) EYE="$2 $3 $4"; shift 4;;
    -at) AT="$2 $3 $4"; shift 4;;
    -up) UP="$2 $3 $4"; shift 4;;
    -fov) FOV=$2; ORTHO=; shift 2;;
    -ortho) ORTHO=$2; shift 2;;
    -size) SIZE="$2 $3"; shift 3;;
    -n) K=$2; shift 2;;
    -depths) DEPTHS=$2; shift 2;;
    -step) STEP=$2; shift 2;;
    -range) RANGE="$2 $3"; shift 3;;
    -nt) NT=$2; shift 2;;
    -h|--help) sed -n '2,20p' "$0"; exit 0;;
    *) echo "miter_to_rayslices.sh: unknown option $1" >&2; exit 2;;
  esac
done
fail() { echo "miter_to_rayslices.sh: $*" >&2; exit 1; }
[ -n "$VOL" ] && [ -n "$TF" ] && [ -n "$OUT" ] || { sed -n '2,20p' "$0" >&2; exit 2; }
[ -f "$VOL" ] || fail "$VOL: volume: no such file"
[ -f "$TF" ] || fail "$TF: transfer function: no such file"
command -v teem-miter >/dev/null || fail "teem-miter missing (apt-get install teem-apps)"
[ -x "$PEERS/miter_render.sh" ] || fail "$PEERS: the peers' scripts are missing (set IBVR_PEERS)"
if [ -z "$CAMS" ] && { [ -z "$EYE" ] || [ -z "$AT" ]; }; then fail "give -eye/-at (and -up) or -cameras FILE.json"; fi

TMP=$(mktemp -d)
trap 'rm -rf "$TMP"' EXIT
# The plan: one line per view "EYE(3) AT(3) UP(3) fov|ortho VALUE W H d1 d2 ...", from the
# cameras and the volume's box (camera.py depthrange convention).
$PY - "$VOL" "$PEERS" "$TMP/plan.txt" "$CAMS" "$EYE" "$AT" "$UP" "$FOV" "$ORTHO" "$SIZE" "$K" "$DEPTHS" <<'EOF'
import json, sys
vol, peers, plan, cams, eye, at, up, fov, ortho, size, k, depths = sys.argv[1:13]
sys.path.insert(0, peers)
import camera
lo, hi = camera.volume_box(vol)
views = []
if cams:
    doc = json.load(open(cams))
    if isinstance(doc, dict):
        doc = doc.get("views", doc.get("cameras"))
    if not isinstance(doc, list) or not doc:
        sys.exit("%s: views: need a non-empty list of cameras" % cams)
    for i, c in enumerate(doc):
        try:
            proj = ("ortho", float(c["ortho_height"])) if "ortho_height" in c else ("fov", float(c.get("fov_deg", 30)))
            views.append(([float(x) for x in c["eye"]], [float(x) for x in c["at"]], [float(x) for x in c["up"]],
                          proj, int(c["width"]), int(c["height"])))
        except (KeyError, TypeError, ValueError) as e:
            sys.exit("%s: views[%d]: bad camera (%s)" % (cams, i, e))
else:
    w, h = (int(x) for x in size.split())
    views.append(([float(x) for x in eye.split()], [float(x) for x in at.split()], [float(x) for x in up.split()],
                  ("ortho", float(ortho)) if ortho else ("fov", float(fov)), w, h))
with open(plan, "w") as f:
    for e, a, u, proj, w, h in views:
        if depths:
            ds = [float(x) for x in depths.split()]
        else:
            dmin, dmax = camera.depth_range(lo, hi, e, a)
            n = int(k)
            ds = [dmin + i * (dmax - dmin) / n for i in range(n)]
        if proj[0] == "fov":
            ds = [max(d, 1e-6) for d in ds]  # miter's near plane must lie in front of the eye
        if any(b <= a2 for a2, b in zip(ds, ds[1:])):
            sys.exit("depths must be strictly increasing")
        f.write(" ".join("%.17g" % x for x in e + a + u) + " %s %.17g %d %d " % (proj[0], proj[1], w, h)
                + " ".join("%.17g" % d for d in ds) + "\n")
EOF

mkdir -p "$OUT"
v=0
while read -r -a P; do
  E=("${P[@]:0:3}") A=("${P[@]:3:3}") U=("${P[@]:6:3}")
  PROJ=(-fov "${P[10]}")
  [ "${P[9]}" = ortho ] && PROJ=(-ortho "${P[10]}")
  W=${P[11]} H=${P[12]}
  VD=$(printf "view_%04d" "$v")
  mkdir -p "$OUT/$VD"
  k=0
  for d in "${P[@]:13}"; do
    EXTRA=()
    [ -n "$STEP" ] && EXTRA+=(-step "$STEP")
    [ -n "$RANGE" ] && EXTRA+=(-range $RANGE)
    # far plane: the box's far depth (miter_rayslices.sh convention), from miter_render.sh's default
    "$PEERS/miter_render.sh" -i "$VOL" -tf "$TF" -o "$TMP/s" -eye "${E[@]}" -at "${A[@]}" -up "${U[@]}" \
      "${PROJ[@]}" -size "$W" "$H" -near "$d" -nt "$NT" -keep-raw 1 "${EXTRA[@]}" >/dev/null \
      || fail "teem-miter failed for view $v slice $k"
    NAME=$(printf "%s/slice_%03d.png" "$VD" "$k")
    $PY "$PEERS/imgtool.py" miter2png "$TMP/s.nrrd" "$TMP/over.png" --rgba "$TMP/rgba.png"
    mv "$TMP/rgba.png" "$OUT/$NAME.tmp" && mv "$OUT/$NAME.tmp" "$OUT/$NAME"
    k=$((k + 1))
  done
  v=$((v + 1))
done < "$TMP/plan.txt"

# views.json last, atomically (RAYSLICES.md §3).
$PY - "$TMP/plan.txt" "$OUT/views.json.tmp" "$(basename "$VOL")" "$(basename "$TF")" "${STEP:-0.005}" <<'EOF'
import json, sys
plan, out, vol, tf, step = sys.argv[1:6]
views = []
for v, line in enumerate(open(plan)):
    t = line.split()
    cam = {"eye": [float(x) for x in t[0:3]], "at": [float(x) for x in t[3:6]], "up": [float(x) for x in t[6:9]]}
    cam["ortho_height" if t[9] == "ortho" else "fov_deg"] = float(t[10])
    cam["width"], cam["height"] = int(t[11]), int(t[12])
    cam["slices"] = [{"depth": float(d), "file": "view_%04d/slice_%03d.png" % (v, k)} for k, d in enumerate(t[13:])]
    views.append(cam)
doc = {"format": "ibvr-rayslices", "version": 1,
       "metadata": {"generator": "scripts/miter_to_rayslices.sh (teem-miter)", "volume": vol, "tf": tf,
                    "step": float(step), "step_along": "view direction"},
       "views": views}
with open(out, "w") as f:
    json.dump(doc, f, indent=1)
    f.write("\n")
EOF
mv "$OUT/views.json.tmp" "$OUT/views.json"
echo "miter_to_rayslices.sh: $v view(s) -> $OUT/views.json"
