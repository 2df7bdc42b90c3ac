#!/usr/bin/env bash
# Part of `make demo`: a real KITTI frame projected with its true and a perturbed calibration.
# Skipped (with a note) when the shared real data is not there.
set -euo pipefail
BIN=${1:-build/bin/calibformer}
SHARED=${2:-../shared}
OUT=${DEMO_OUT:-demo}
FRAME="$SHARED/realdata/kitti_object_000001"
if [ ! -d "$FRAME" ]; then
  echo "demo: $FRAME not found; skipping the real-frame overlay" >&2
  exit 0
fi
mkdir -p "$OUT"
"$BIN" project --image "$FRAME/000001.png" --cloud "$FRAME/000001.bin" --calib "$FRAME/000001.txt" \
  --out "$OUT/real_overlay_true.png" --json > "$OUT/real_overlay_true.json"
"$BIN" project --image "$FRAME/000001.png" --cloud "$FRAME/000001.bin" --calib "$FRAME/000001.txt" \
  --perturb-t-cm 20 --perturb-r-deg 5 --seed 1 --out "$OUT/real_overlay_perturbed.png"
echo "demo: real KITTI frame overlays in $OUT/real_overlay_true.png and real_overlay_perturbed.png" >&2
