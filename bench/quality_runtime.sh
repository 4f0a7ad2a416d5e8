#!/bin/bash
# bench/quality_runtime.sh: image quality of the opacity light field at novel views (issue 5, "Quality").
#
# usage: bench/quality_runtime.sh [-dir OUT] [-bake PATH] [-render PATH] [-data DIR]
#          [-volumes "ct_head ct_tooth ct_chest"] (also mri_head, and angio, bonsai, neghip, isabel: the
#          shared volumes nothing was tuned on) [-spacings "4 8"] [-size 256] [-key-size K] [-slices 20] [-novel 12]
#          [-proxies "iso sphere clip"] [-proxy-case ct_head:4] [-tf "TF | NAME:TF ..."]
#          [-supersample S] [-filter linear|cubic] [-bake-args "ARGS"] [-render-args "ARGS"] [-keep]
#          [-cameras midway|edge|random]
#
# Per volume V and ring spacing S (degrees):
#   ibvr-bake bake V --tf TF --views rings:6:S --slices N --size KxK [--supersample SS] -o A.olf
#     (timed; asset size)
#     N = -slices (default 20); SS = -supersample (default 1: none)
#     K = -key-size (default: -size N, the novel views' size)
#   novel cameras MIDWAY between key views: the key cameras come from `ibvr-bake inspect --json A.olf`;
#     each novel eye is half a step in azimuth and half a step in latitude away from a key eye, i.e.
#     in the middle of the 4 key views around it (the farthest point from all key views); -novel N of
#     them, spread evenly in azimuth and cycling over the 5 gaps between the 6 rings.
#     -cameras edge: instead, half a step in azimuth from a key eye on its own ring (midway between
#     two neighbours of one ring, where their lookups fall near their texel rows); -cameras random:
#     uniform in azimuth and in latitude within the rings' span (Python random.Random(22)). Both are
#     docs/benchmarks.md's "Other cameras than the midway ones" sets (made the same way there).
#   ibvr-render A.olf --views novel.json --over 0,0,0 --filter F -o LF/   (F = -filter, default linear)
#   ibvr-bake truth V --tf TF --views novel.json --over 0,0,0 -o TRUTH/
#   bench/quality_metrics.py LF TRUTH: PSNR (RGB over black, peak 1) and SSIM (Wang 2004, luma,
#     11x11 Gaussian sigma 1.5), mean and minimum over the novel views.
#   the resampling limit (bench/resampling_limit.py): truth at 6 key cameras (KxK; rendered at SS*K
#     and box-filtered down, as the bake does), looked up with filter F a sub-pixel phase away,
#     against truth rendered there: about what a light field with perfect geometry that looks its
#     key views up that way would score (an estimate, not a bound); columns limit_mean / limit_min.
#   the same limit at the novel cameras themselves (each one's key view is its own truth at KxK, looked
#     up at 8 sub-pixel phases; per camera the PSNR of the mean error over its phases): the limit of
#     exactly the views the row scores, which can lie well below the key cameras' one where a novel
#     view sees an edge-on face; columns nlimit_mean / nlimit_min.
#   the antialiased truth: truth at the novel cameras at 4x the size, box-filtered 4 x 4 down
#     (resampling_limit.py antialias). Columns aa_mean / aa_min: the light field against it;
#     aa_ceil_mean / aa_ceil_min: it against the point-sampled truth, what an ideal antialiased
#     renderer would score there (the point-sampled truth of a steep TF on coarse voxels aliases).
# The proxy comparison (-proxy-case, default ct_head at 4 degrees) adds, for the same volume and
# spacing, the wrapped isosurface (--proxy iso) and the default proxy clipped (--clip 0,1,0,0 in
# BOTH bake and truth: the half y >= 0 is kept). The main sweep's rows are "sphere", the bake's
# default proxy since 2026-12-24 (passed as --proxy sphere, so a row means the same whatever the
# default).
# TF: ct-bone for ct_head and ct_chest, generic for the others (what the bake picks for them:
# their uint8 and float ranges are not Hounsfield units).
# -tf overrides it: a bare TF (a built-in preset or a file) for every volume, NAME:TF for one, e.g.
# -tf "ct_head:ct-skin ct_chest:ct-skin". The TF and the slice count of each row are the table's
# last two columns.
# Spacing 2 gives 6 x 180 = 1080 views (about twice the bake time of 4 degrees); pass -spacings "2 4 8".
# -bake-args appends ARGS (split on spaces) to every bake, e.g. "--faces 40000 --alpha 1" to try a
# tighter proxy; -render-args appends ARGS to every ibvr-render, e.g. "--no-depth-correction".
# Prints a table at the end and writes it to OUT/quality.tsv. Exit 1 if any step failed (the table
# marks the failed rows FAILED and names the log).
set -uo pipefail
HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
ROOT="$(cd "$HERE/.." && pwd)"
PY=/usr/bin/python3
DATA="${IBVR_DATA:?set IBVR_DATA to the shared data folder (it holds volumes/)}"
DIR=quality_out VOLUMES="ct_head ct_tooth ct_chest" SPACINGS="4 8" SIZE=256 KEY_SIZE= NOVEL=12 CAMERAS=midway
PROXIES="iso sphere clip" PROXY_CASE="ct_head:4" KEEP=0 BAKE_ARGS="" RENDER_ARGS= TF_SPEC= SLICES=20
SUPERSAMPLE=1 FILTER=linear
BAKE="${IBVR_BAKE:-}" RENDER="${IBVR_RENDER:-}"
while [ $# -gt 0 ]; do
  case "$1" in
    -dir) DIR=$2; shift 2;;
    -bake) BAKE=$2; shift 2;;
    -render) RENDER=$2; shift 2;;
    -data) DATA=$2; shift 2;;
    -volumes) VOLUMES=$2; shift 2;;
    -spacings) SPACINGS=$2; shift 2;;
    -size) SIZE=$2; shift 2;;
    -key-size) KEY_SIZE=$2; shift 2;;
    -slices) SLICES=$2; shift 2;;
    -supersample) SUPERSAMPLE=$2; shift 2;;
    -filter) FILTER=$2; shift 2;;
    -novel) NOVEL=$2; shift 2;;
    -cameras) CAMERAS=$2; shift 2;;
    -proxies) PROXIES=$2; shift 2;;
    -proxy-case) PROXY_CASE=$2; shift 2;;
    -tf) TF_SPEC=$2; shift 2;;
    -bake-args) BAKE_ARGS=$2; shift 2;;
    -render-args) RENDER_ARGS=$2; shift 2;;
    -keep) KEEP=1; shift;;
    -h|--help) awk 'NR > 1 && /^#/ { sub(/^# ?/, ""); print; next } NR > 1 { exit }' "$0"; exit 0;;
    *) echo "quality_runtime.sh: unknown option $1 (see -h)" >&2; exit 2;;
  esac
done
case "$SIZE" in ''|*[!0-9]*) echo "quality_runtime.sh: -size: not a positive integer: $SIZE" >&2; exit 2;; esac
[ -n "$KEY_SIZE" ] || KEY_SIZE=$SIZE
case "$KEY_SIZE" in ''|*[!0-9]*) echo "quality_runtime.sh: -key-size: not a positive integer: $KEY_SIZE" >&2; exit 2;; esac
case "$SLICES" in ''|*[!0-9]*|0) echo "quality_runtime.sh: -slices: not a positive integer: $SLICES" >&2; exit 2;; esac
case "$SUPERSAMPLE" in ''|*[!0-9]*|0) echo "quality_runtime.sh: -supersample: not a positive integer: $SUPERSAMPLE" >&2; exit 2;; esac
case "$FILTER" in linear|cubic) ;; *) echo "quality_runtime.sh: -filter: linear or cubic, not $FILTER" >&2; exit 2;; esac
case "$NOVEL" in ''|*[!0-9]*|0) echo "quality_runtime.sh: -novel: not a positive integer: $NOVEL" >&2; exit 2;; esac
case "$CAMERAS" in midway|edge|random) ;; *) echo "quality_runtime.sh: -cameras: midway, edge or random, not $CAMERAS" >&2; exit 2;; esac
# Default tools: the most recently built ones among ROOT/build*/ (several build dirs can coexist and
# the alphabetically first may be stale). The paths used are printed in each case's log.
newest() { ls -t "$@" 2>/dev/null | head -n 1; }
[ -n "$BAKE" ] || BAKE=$(newest "$ROOT"/build*/baker/ibvr-bake)
[ -n "$RENDER" ] || RENDER=$(newest "$ROOT"/build*/samples/render/ibvr-render)
[ -x "$BAKE" ] || { echo "quality_runtime.sh: ibvr-bake not found (build it or pass -bake PATH)" >&2; exit 1; }
[ -x "$RENDER" ] || { echo "quality_runtime.sh: ibvr-render not found (build it or pass -render PATH)" >&2; exit 1; }
mkdir -p "$DIR" || exit 1

volume_of() {
  case "$1" in
    ct_head) echo "$DATA/volumes/ct_head_headsq_64x64x93_int16.nrrd";;
    ct_tooth) echo "$DATA/volumes/ct_tooth_103x94x161_uint8.nrrd";;
    ct_chest) echo "$DATA/volumes/ct_chest_lidc2_256x256x133_uint8.nrrd";;
    mri_head) echo "$DATA/volumes/mri_head_headmrvolume_48x62x42_uint8.nrrd";;
    angio) echo "$DATA/volumes/angio_aneurism_256x256x256_uint8.nrrd";;
    bonsai) echo "$DATA/volumes/ct_bonsai_256x256x256_uint8.nrrd";;
    neghip) echo "$DATA/volumes/sim_neghip_64x64x64_uint8.nrrd";;
    isabel) echo "$DATA/volumes/sim_isabel_velmag_t30_125x125x25_float32.nrrd";;
    *) return 1;;
  esac
}
tf_of() {  # NAME: the -tf entry for NAME, else a bare -tf entry, else the default
  local item tf=""
  for item in $TF_SPEC; do
    case "$item" in
      "$1":*) echo "${item#*:}"; return;;
      *:*) ;;
      *) tf=$item;;
    esac
  done
  [ -n "$tf" ] && { echo "$tf"; return; }
  case "$1" in ct_head|ct_chest) echo ct-bone;; *) echo generic;; esac
}

# Novel cameras midway between the key views of a rings:R:S asset (see the header).
novel_cameras() {  # INSPECT.json OUT.json (INSPECT.json: `ibvr-bake inspect --json` of the asset)
  "$PY" -c '
import json, math, random, sys
n_novel, size, out, mode = int(sys.argv[1]), int(sys.argv[2]), sys.argv[3], sys.argv[4]
cams = json.load(sys.stdin)["cameras"]
if not cams:
    sys.exit("asset has no cameras")
def polar(c):
    d = [c["eye"][i] - c["at"][i] for i in range(3)]
    r = math.sqrt(sum(v * v for v in d))
    return r, math.degrees(math.asin(d[2] / r)), math.degrees(math.atan2(d[1], d[0]))
rings = {}
for c in cams:
    r, lat, az = polar(c)
    rings.setdefault(round(lat, 3), []).append((az, r, c))
lats = sorted(rings)
if len(lats) < 2:
    sys.exit("need at least 2 rings of latitude, found %d" % len(lats))
novel = []
rnd = random.Random(22)
for k in range(n_novel):
    g = k % (len(lats) - 1)                       # gap between ring g and g+1
    lo, hi = rings[lats[g]], rings[lats[g + 1]]
    lo = sorted(lo, key=lambda t: t[0])
    n = len(lo)
    step = 360.0 / n
    j = int(round(k * n / n_novel)) % n           # spread evenly in azimuth
    az0, r0, c0 = lo[j]
    # Neighbouring rings have the same azimuths in rings:R:S; check, since otherwise "midway" is not.
    if len(hi) != n:
        sys.exit("rings at %.3f and %.3f deg hold %d and %d views" % (lats[g], lats[g + 1], n, len(hi)))
    r1 = min(hi, key=lambda t: abs((t[0] - az0 + 180.0) % 360.0 - 180.0))[1]
    lat = math.radians(0.5 * (lats[g] + lats[g + 1]))
    az = math.radians(az0 + 0.5 * step)
    r = 0.5 * (r0 + r1)
    if mode == "edge":      # midway between two neighbours on ring g (same latitude)
        lat, r = math.radians(lats[g]), r0
    elif mode == "random":  # uniform in azimuth, latitude within the span of the rings (seeded)
        lat = math.radians(rnd.uniform(lats[0], lats[-1]))
        az = rnd.uniform(0.0, 2.0 * math.pi)
    at = c0["at"]
    eye = [at[0] + r * math.cos(lat) * math.cos(az), at[1] + r * math.cos(lat) * math.sin(az),
           at[2] + r * math.sin(lat)]
    cam = {"eye": eye, "at": at, "up": c0["up"], "width": size, "height": size}
    if "fov_deg" in c0:
        cam["fov_deg"] = c0["fov_deg"]
    else:
        cam["ortho_height"] = c0["ortho_height"]
    novel.append(cam)
with open(out, "w") as f:
    json.dump(novel, f, indent=1)
' "$NOVEL" "$SIZE" "$2" "$CAMERAS" < "$1"
}

now() { date +%s.%N; }
TSV="$DIR/quality.tsv"
printf 'dataset\tspacing\tproxy\tkey_size\tviews\tbake_s\tasset_MB\tpsnr_mean\tpsnr_min\tssim_mean\tssim_min\tlimit_mean\tlimit_min\tnlimit_mean\tnlimit_min\taa_mean\taa_min\taa_ceil_mean\taa_ceil_min\ttf\tslices\tsupersample\tfilter\n' > "$TSV"
FAILED=0

# limit_of CAMERAS.json DIR N PHASES: the resampling limit (bench/resampling_limit.py) at N of the
# cameras (0: all), PHASES sub-pixel phases each; prints its "limit n=.. psnr_mean=.." line. Uses
# run_case's vol, tf, truth_extra and log.
limit_of() {
  local cams=$1 dir=$2 n=$3 phases=$4
  rm -rf "$dir"
  "$PY" "$HERE/resampling_limit.py" cameras "$KEY_SIZE" "$SIZE" "$dir" -n "$n" -phases "$phases" \
    -supersample "$SUPERSAMPLE" < "$cams" >> "$log" 2>&1 &&
    "$BAKE" truth "$vol" --tf "$tf" --views "$dir/key.json" "${truth_extra[@]}" --over 0,0,0 -o "$dir/key" >> "$log" 2>&1 &&
    "$BAKE" truth "$vol" --tf "$tf" --views "$dir/shifted.json" "${truth_extra[@]}" --over 0,0,0 -o "$dir/shifted" \
      >> "$log" 2>&1 &&
    "$PY" "$HERE/resampling_limit.py" score "$KEY_SIZE" "$SIZE" "$dir/key" "$dir/shifted" -phases "$phases" \
      -supersample "$SUPERSAMPLE" -filter "$FILTER" 2>> "$log"
}

# run_case NAME SPACING PROXYKIND: one bake + novel renders + truth + metrics, one table row.
run_case() {
  local name=$1 s=$2 kind=$3 vol tf case_dir bake_extra=() truth_extra=()
  vol=$(volume_of "$name") || { echo "quality_runtime.sh: unknown volume $name" >&2; FAILED=1; return; }
  tf=$(tf_of "$name")
  case "$kind" in
    iso) bake_extra=(--proxy iso);;
    sphere) bake_extra=(--proxy sphere);;
    clip) bake_extra=(--clip 0,1,0,0); truth_extra=(--clip 0,1,0,0);;
    *) echo "quality_runtime.sh: unknown proxy kind $kind (iso, sphere, clip)" >&2; FAILED=1; return;;
  esac
  case_dir="$DIR/${name}_s${s}_${kind}"
  mkdir -p "$case_dir"
  local log="$case_dir/log.txt" asset="$case_dir/A.olf" row_fail=""
  : > "$log"
  if [ ! -r "$vol" ]; then
    row_fail="volume $vol missing (set IBVR_DATA or -data)"
  fi
  echo "== $name rings:6:$s proxy=$kind tf=$tf" >&2
  local t0 t1 bake_s=nan size_mb=nan views=nan
  if [ -z "$row_fail" ]; then
    [ "$SUPERSAMPLE" = 1 ] || bake_extra+=(--supersample "$SUPERSAMPLE")
    local cmd=("$BAKE" bake "$vol" --tf "$tf" --views "rings:6:$s" --slices "$SLICES" --size "${KEY_SIZE}x${KEY_SIZE}"
               "${bake_extra[@]}" $BAKE_ARGS -o "$asset")
    echo "\$ ${cmd[*]}" >> "$log"
    t0=$(now)
    if "${cmd[@]}" >> "$log" 2>&1; then
      t1=$(now)
      bake_s=$(awk -v a="$t0" -v b="$t1" 'BEGIN{printf "%.1f", b-a}')
      size_mb=$(awk -v n="$(stat -c %s "$asset")" 'BEGIN{printf "%.2f", n/1e6}')
    else
      row_fail="bake failed"
    fi
  fi
  if [ -z "$row_fail" ]; then
    # The asset's cameras, read once: novel cameras, view count and resampling limit use them.
    if ! "$BAKE" inspect --json "$asset" > "$case_dir/inspect.json" 2>> "$log"; then
      row_fail="inspect failed"
    elif ! novel_cameras "$case_dir/inspect.json" "$case_dir/novel.json" >> "$log" 2>&1; then
      row_fail="novel cameras failed"
    fi
    views=$("$PY" -c 'import json,sys; print(len(json.load(open(sys.argv[1]))["cameras"]))' "$case_dir/inspect.json" 2>/dev/null || echo nan)
  fi
  if [ -z "$row_fail" ]; then
    rm -rf "$case_dir/lf" "$case_dir/truth"
    local rcmd=("$RENDER" "$asset" --views "$case_dir/novel.json" --over 0,0,0 --filter "$FILTER" $RENDER_ARGS
                -o "$case_dir/lf")
    local tcmd=("$BAKE" truth "$vol" --tf "$tf" --views "$case_dir/novel.json" "${truth_extra[@]}"
                --over 0,0,0 -o "$case_dir/truth")
    echo "\$ ${rcmd[*]}" >> "$log"
    "${rcmd[@]}" >> "$log" 2>&1 || row_fail="ibvr-render failed"
    echo "\$ ${tcmd[*]}" >> "$log"
    "${tcmd[@]}" >> "$log" 2>&1 || row_fail="${row_fail:+$row_fail, }truth failed"
  fi
  local lim_mean=nan lim_min=nan nlim_mean=nan nlim_min=nan lline nline
  if [ -z "$row_fail" ]; then
    if lline=$(limit_of "$case_dir/inspect.json" "$case_dir/limit" 6 1); then
      echo "$lline" >> "$log"
      lim_mean=$(sed -n 's/.*psnr_mean=\([^ ]*\).*/\1/p' <<< "$lline")
      lim_min=$(sed -n 's/.*psnr_min=\([^ ]*\).*/\1/p' <<< "$lline")
    else
      row_fail="resampling limit failed"
    fi
  fi
  if [ -z "$row_fail" ]; then
    if nline=$(limit_of "$case_dir/novel.json" "$case_dir/novel_limit" 0 8); then
      echo "novel cameras: $nline" >> "$log"
      nlim_mean=$(sed -n 's/.*psnr_mean=\([^ ]*\).*/\1/p' <<< "$nline")
      nlim_min=$(sed -n 's/.*psnr_min=\([^ ]*\).*/\1/p' <<< "$nline")
    else
      row_fail="resampling limit at the novel cameras failed"
    fi
  fi
  local aa_mean=nan aa_min=nan aac_mean=nan aac_min=nan
  if [ -z "$row_fail" ]; then
    local ad="$case_dir/antialiased" aline acline
    rm -rf "$ad"
    mkdir -p "$ad"
    if "$PY" -c 'import json, sys
n = json.load(open(sys.argv[1]))
for c in n:
    c["width"], c["height"] = 4 * c["width"], 4 * c["height"]
json.dump(n, open(sys.argv[2], "w"), indent=1)' "$case_dir/novel.json" "$ad/novel_x4.json" >> "$log" 2>&1 &&
       "$BAKE" truth "$vol" --tf "$tf" --views "$ad/novel_x4.json" "${truth_extra[@]}" --over 0,0,0 -o "$ad/x4" >> "$log" 2>&1 &&
       "$PY" "$HERE/resampling_limit.py" antialias 4 "$ad/x4" "$ad/truth" >> "$log" 2>&1 &&
       aline=$("$PY" "$HERE/quality_metrics.py" --quiet "$case_dir/lf" "$ad/truth" 2>> "$log") &&
       acline=$("$PY" "$HERE/quality_metrics.py" --quiet "$ad/truth" "$case_dir/truth" 2>> "$log"); then
      echo "against the antialiased truth: $aline; the antialiased truth against the truth: $acline" >> "$log"
      aa_mean=$(sed -n 's/.*psnr_mean=\([^ ]*\).*/\1/p' <<< "$aline")
      aa_min=$(sed -n 's/.*psnr_min=\([^ ]*\).*/\1/p' <<< "$aline")
      aac_mean=$(sed -n 's/.*psnr_mean=\([^ ]*\).*/\1/p' <<< "$acline")
      aac_min=$(sed -n 's/.*psnr_min=\([^ ]*\).*/\1/p' <<< "$acline")
      rm -rf "$ad/x4"
    else
      row_fail="antialiased truth failed"
    fi
  fi
  local line=""
  if [ -z "$row_fail" ]; then
    echo "\$ $PY $HERE/quality_metrics.py --label ${name}_s${s}_${kind} $case_dir/lf $case_dir/truth" >> "$log"
    "$PY" "$HERE/quality_metrics.py" --label "${name}_s${s}_${kind}" --json "$case_dir/metrics.json" \
      "$case_dir/lf" "$case_dir/truth" >> "$log" 2>&1 || row_fail="metrics failed"
    line=$(tail -n 1 "$log")
  fi
  if [ -n "$row_fail" ]; then
    echo "quality_runtime.sh: $name rings:6:$s $kind: $row_fail (see $log)" >&2
    printf '%s\t%s\t%s\t%s\t%s\t%s\t%s\tFAILED\t%s\t-\t-\t-\t-\t-\t-\t-\t-\t-\t-\t%s\t%s\t%s\t%s\n' "$name" "$s" "$kind" "$KEY_SIZE" "$views" "$bake_s" "$size_mb" "$log" "$tf" "$SLICES" "$SUPERSAMPLE" "$FILTER" >> "$TSV"
    FAILED=1
    return
  fi
  local pm pn sm sn
  pm=$(sed -n 's/.*psnr_mean=\([^ ]*\).*/\1/p' <<< "$line")
  pn=$(sed -n 's/.*psnr_min=\([^ ]*\).*/\1/p' <<< "$line")
  sm=$(sed -n 's/.*ssim_mean=\([^ ]*\).*/\1/p' <<< "$line")
  sn=$(sed -n 's/.*ssim_min=\([^ ]*\).*/\1/p' <<< "$line")
  printf '%s\t%s\t%s\t%s\t%s\t%s\t%s\t%s\t%s\t%s\t%s\t%s\t%s\t%s\t%s\t%s\t%s\t%s\t%s\t%s\t%s\t%s\t%s\n' "$name" "$s" "$kind" "$KEY_SIZE" "$views" "$bake_s" \
    "$size_mb" "$pm" "$pn" "$sm" "$sn" "$lim_mean" "$lim_min" "$nlim_mean" "$nlim_min" "$aa_mean" "$aa_min" "$aac_mean" "$aac_min" "$tf" "$SLICES" "$SUPERSAMPLE" "$FILTER" >> "$TSV"
  echo "   $line  limit=${lim_mean}/${lim_min} at the novel cameras ${nlim_mean}/${nlim_min}; against the antialiased truth ${aa_mean}/${aa_min} (its ceiling ${aac_mean}/${aac_min})  bake=${bake_s}s asset=${size_mb}MB" >&2
  [ "$KEEP" = 1 ] || rm -f "$asset"
}

for name in $VOLUMES; do
  for s in $SPACINGS; do
    run_case "$name" "$s" sphere
  done
done
pc_name=${PROXY_CASE%%:*} pc_s=${PROXY_CASE##*:}
if [ -n "$PROXY_CASE" ]; then
  for kind in $PROXIES; do
    # The sphere row of the proxy case is the main sweep's when that ran it.
    if [ "$kind" = sphere ] && grep -q "^$pc_name	$pc_s	sphere	" "$TSV"; then continue; fi
    run_case "$pc_name" "$pc_s" "$kind"
  done
fi

echo
column -t -s $'\t' "$TSV" 2>/dev/null || cat "$TSV"
echo "(novel views: $NOVEL per row, ${SIZE}x${SIZE}, cameras $CAMERAS (midway: between 4 key views); key views ${KEY_SIZE}x${KEY_SIZE};"
echo " PSNR in dB over black; limit: the resampling limit at 6 key cameras, nlimit: at the novel cameras,"
echo " bench/resampling_limit.py; aa: against the truth antialiased 4 x 4, aa_ceil: that truth against the"
echo " point-sampled one; table in $TSV)"
exit $FAILED
