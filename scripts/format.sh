#!/usr/bin/env bash
# scripts/format.sh [--check]: applies the house format (.clang-format, clang-format-14) to every
# C and C++ source under version control; --check changes nothing and fails, listing the files,
# when any file differs from its formatted self (scripts/test.sh runs it so).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root"
cf=$(command -v clang-format-14 || command -v clang-format || true)
[ -n "$cf" ] || { echo "format.sh: clang-format not found (apt-get install clang-format)" >&2; exit 2; }
mapfile -t files < <(git ls-files 'baker/*' 'formats/*' 'runtime/*' 'samples/*' 'tests/*' 'bench/*' 'fuzz/*' \
  | grep -E '\.(c|cpp|h|hpp)$')
if [ "${1:-}" = "--check" ]; then
  bad=()
  for f in "${files[@]}"; do
    "$cf" --style=file "$f" | cmp -s - "$f" || bad+=("$f")
  done
  if [ ${#bad[@]} -gt 0 ]; then
    printf 'format.sh: not formatted (run scripts/format.sh): %s\n' "${bad[@]}" >&2
    exit 1
  fi
  echo "format: ${#files[@]} files formatted"
else
  "$cf" -i --style=file "${files[@]}"
fi
