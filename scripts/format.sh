#!/usr/bin/env bash
# The C++ format of the tree (.clang-format, clang-format 14): every tracked .cpp and .h.
#   scripts/format.sh check  - lists the files that differ and exits 1 when some do
#   scripts/format.sh fix    - rewrites them in place
set -euo pipefail
cd "$(dirname "$0")/.."
mode=${1:-check}
format=$(command -v clang-format-14 || command -v clang-format || true)
if [ -z "$format" ]; then
  echo "format.sh: clang-format not found (make setup installs clang-format)" >&2
  exit 2
fi
# Tracked and new (not ignored) files that exist: a deletion not yet committed is no file.
mapfile -t files < <(git ls-files --cached --others --exclude-standard '*.cpp' '*.h' |
                       while read -r f; do [ -f "$f" ] && echo "$f"; done | sort -u)
case "$mode" in
  fix) "$format" -i --style=file "${files[@]}" ;;
  check)
    if ! out=$("$format" --style=file --dry-run --Werror "${files[@]}" 2>&1); then
      bad=$(echo "$out" | grep -o '^[^:]*:[0-9]*:[0-9]*: error' | cut -d: -f1 | sort -u)
      if [ -z "$bad" ]; then echo "$out" >&2; exit 2; fi
      echo "$bad" | sed 's/$/ differs from .clang-format/; s/^/format: /' >&2
      echo "format: $(echo "$bad" | wc -l) of ${#files[@]} files differ; run make format" >&2
      exit 1
    fi
    echo "format: ${#files[@]} files follow .clang-format" >&2
    ;;
  *) echo "format.sh: unknown mode '$mode' (check | fix)" >&2; exit 2 ;;
esac
