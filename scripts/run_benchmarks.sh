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
  elif [ "$(basename "$b")" = loader_benchmark ]; then
    "$BUILD/bin/calibformer" synth --out "$BUILD/bench_data" --sequences 3 --frames 8 --seed 7 --quiet
    "$b" "$BUILD/bench_data" configs/cpu.yaml 6
  else
    "$b"
  fi
done
