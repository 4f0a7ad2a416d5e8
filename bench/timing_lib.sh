# bench/timing_lib.sh: helpers shared by the side-by-side timing and comparison scripts (source it;
# it only defines functions).
# busy: % of all CPUs busy during 1 s (other processes), from /proc/stat.
busy() {
  local a b c d e f g t1 t2 i1 i2
  read -r _ a b c d e f g _ < /proc/stat; t1=$((a+b+c+d+e+f+g)); i1=$d
  sleep 1
  read -r _ a b c d e f g _ < /proc/stat; t2=$((a+b+c+d+e+f+g)); i2=$d
  echo $(( 100 * ( (t2-t1) - (i2-i1) ) / (t2-t1) ))
}
# min A B: the smaller number; A may be empty (the first round).
min() { awk -v a="$1" -v b="$2" 'BEGIN{ if (a == "" || b + 0 < a + 0) print b; else print a }'; }

# compare_options SCRIPT EXTRA "$@": the options of the comparisons against a peer
# (compare_truth.sh, compare_shaded.sh). -dir, -cases, -size and -bake set DIR, CASES, SIZE and
# BAKE; EXTRA names the script's own options as "-option=VARIABLE ...", each taking a value; -h
# prints the script's header comment (from line 2 to the first line that is not a comment: a
# line count kept by hand had drifted into printing code) and exits 0; any other option exits 2.
compare_options() {
  local script=$1 extra=$2 pair var
  shift 2
  while [ $# -gt 0 ]; do
    case "$1" in
      -dir) DIR=$2; shift 2;;
      -cases) CASES=$2; shift 2;;
      -size) SIZE=$2; shift 2;;
      -bake) BAKE=$2; shift 2;;
      -h|--help) awk 'NR > 1 && !/^#/ { exit } NR > 1' "$0"; exit 0;;
      *)
        var=""
        for pair in $extra; do [ "$1" = "${pair%%=*}" ] && var=${pair#*=}; done
        [ -n "$var" ] || { echo "$script: unknown option $1" >&2; exit 2; }
        printf -v "$var" '%s' "$2"; shift 2;;
    esac
  done
}

# compare_find_bake SCRIPT: BAKE, when empty, becomes the first ibvr-bake built under ROOT (build/,
# then build*/); exits 1 naming SCRIPT when there is none.
compare_find_bake() {
  local b
  if [ -z "$BAKE" ]; then
    for b in "$ROOT"/build/baker/ibvr-bake "$ROOT"/build*/baker/ibvr-bake; do [ -x "$b" ] && BAKE=$b && break; done
  fi
  [ -x "$BAKE" ] || { echo "$1: ibvr-bake not found (build it or pass -bake PATH)" >&2; exit 1; }
}
