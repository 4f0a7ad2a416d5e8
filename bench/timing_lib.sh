# bench/timing_lib.sh: helpers shared by the side-by-side timing scripts (source it).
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
