#!/usr/bin/env bash
# bench/bake_ab.sh OLD_IBVR_BAKE NEW_IBVR_BAKE [REPS]: two builds of ibvr-bake on the same bakes in
# the same run, in turn (old, new, old, new ...), at the seed paper's head configuration (rings:6:4,
# 20 slices, 256²): the CT head with the defaults and with `--fitted`, the CT chest with the
# defaults. Prints each bake's wall time and peak RSS (/usr/bin/time) and its slices / keyviews
# stages, and checks that the two builds wrote the same bytes (cmp). Take it on a quiet machine.
# Needs IBVR_DATA (default /work/shared/data). docs/benchmarks.md ("Composing while the next view
# renders") quotes it.
set -euo pipefail
OLD=$1
NEW=$2
REPS=${3:-1}
DATA=${IBVR_DATA:-/work/shared/data}/volumes
HEAD=$DATA/ct_head_headsq_64x64x93_int16.nrrd
CHEST=$DATA/ct_chest_lidc2_256x256x133_uint8.nrrd
OUT=$(mktemp -d)
trap 'rm -rf "$OUT"' EXIT
echo "# bake A/B on $(nproc) cores, $(date -u +%FT%TZ)"
one() {  # one LABEL BIN VOLUME ARGS...
  local label=$1 bin=$2 vol=$3 wall rss
  shift 3
  /usr/bin/time -f "%e %M" -o "$OUT/time.txt" "$bin" bake "$vol" --tf ct-bone --views rings:6:4 --slices 20 \
    --size 256x256 "$@" -o "$OUT/$label.olf" >"$OUT/$label.log" 2>&1
  read -r wall rss <"$OUT/time.txt"
  echo "$label wall=${wall}s rss=$((rss / 1024))MB $(grep -E '^  (slices|keyviews) ' "$OUT/$label.log" |
    awk '{printf "%s=%s ", $1, $2}')"
}
for c in "head:$HEAD:" "chest:$CHEST:" "head_fit:$HEAD:--fitted"; do
  IFS=: read -r name vol args <<<"$c"
  for rep in $(seq "$REPS"); do
    # shellcheck disable=SC2086  # args: several words on purpose
    one "${name}_old_$rep" "$OLD" "$vol" $args
    # shellcheck disable=SC2086
    one "${name}_new_$rep" "$NEW" "$vol" $args
  done
  if cmp -s "$OUT/${name}_old_1.olf" "$OUT/${name}_new_1.olf"; then
    echo "$name: the same bytes"
  else
    echo "$name: the bytes differ"
  fi
done
