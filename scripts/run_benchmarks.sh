#!/usr/bin/env bash
# Runs every benchmark program that was built (make bench). Each prints its measured figure and
# the ratio to a reference measured in the same run.
set -uo pipefail
BUILD=${1:-build}
SHARED=${SHARED_DIR:-../shared}
FRAME="$SHARED/realdata/kitti_object_000001"
for b in "$BUILD"/benchmarks/*_benchmark; do
  [ -x "$b" ] || continue
  echo "== $(basename "$b")"
  if [ "$(basename "$b")" = projection_benchmark ] && [ -f "$FRAME/000001.bin" ]; then
    "$b" "$FRAME/000001.bin" "$FRAME/000001.txt"
  else
    "$b"
  fi
done
