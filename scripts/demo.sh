#!/usr/bin/env bash
# `make demo` (first version): project a real KITTI scan into its image with the true
# calibration and with a perturbed one, and write the overlays under demo/.
set -euo pipefail
BIN=${1:-build/bin/calibformer}
SHARED=${2:-../shared}
FRAME="$SHARED/realdata/kitti_object_000001"
if [ ! -d "$FRAME" ]; then
  echo "demo: $FRAME not found (set SHARED_DIR=... to the folder holding realdata/)" >&2
  exit 1
fi
mkdir -p demo
"$BIN" project --image "$FRAME/000001.png" --cloud "$FRAME/000001.bin" --calib "$FRAME/000001.txt" \
  --out demo/overlay_true.png --json
"$BIN" project --image "$FRAME/000001.png" --cloud "$FRAME/000001.bin" --calib "$FRAME/000001.txt" \
  --perturb-t-cm 20 --perturb-r-deg 5 --seed 1 --out demo/overlay_perturbed.png
echo "demo: wrote demo/overlay_true.png (true calibration) and demo/overlay_perturbed.png" >&2
