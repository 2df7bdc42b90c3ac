#!/usr/bin/env bash
# `make demo`: the main job on the embedded default data, end to end, in about 11 minutes here.
#   1. generate a small synthetic KITTI-layout set (calibformer synth; resumes if present)
#   2. train configs/cpu.yaml for a bounded time (DEMO_TRAIN_MINUTES, default 8)
#   3. evaluate on the held-out synthetic sequence with the shipped deviation file (+-0.5 m, +-5 deg)
#   4. write demo/report.md: the paper-format table (initial deviation vs model), latency,
#      the loss curve and overlays
# Flags (environment): DEMO_TRAIN_MINUTES=60 to train longer, DEMO_RESUME=1 to continue training,
# DEMO_SEQUENCES / DEMO_FRAMES for a bigger set, DEMO_DEVICE=cuda on a GPU machine.
set -euo pipefail
BIN=${1:-build/bin/calibformer}
OUT=${DEMO_OUT:-demo}
MINUTES=${DEMO_TRAIN_MINUTES:-8}
SEQUENCES=${DEMO_SEQUENCES:-5}
FRAMES=${DEMO_FRAMES:-16}
DEVICE=${DEMO_DEVICE:-cpu}
mkdir -p "$OUT"
t0=$(date +%s)
echo "demo: [1/5] synthetic data: $SEQUENCES sequences x $FRAMES frames -> $OUT/data" >&2
"$BIN" synth --out "$OUT/data" --sequences "$SEQUENCES" --frames "$FRAMES" --seed 2024
t1=$(date +%s)
echo "demo: [2/5] training configs/cpu.yaml for up to $MINUTES min -> $OUT/run" >&2
resume=()
if [ "${DEMO_RESUME:-0}" = 1 ]; then resume=(--resume); fi
"$BIN" train --config configs/cpu.yaml --data "$OUT/data" --out "$OUT/run" --preset synthetic \
  --max-minutes "$MINUTES" --device "$DEVICE" "${resume[@]}" \
  --set train.batch_size=4 --set train.epochs=1000 --set train.lr=3e-4 \
  --set train.warmup_steps=20 --set data.max_val_frames=16 > "$OUT/train_summary.json"
t2=$(date +%s)
echo "demo: [3/5] evaluating on the held-out synthetic sequence -> $OUT/eval" >&2
ckpt="$OUT/run/best.pt"; [ -f "$ckpt" ] || ckpt="$OUT/run/last.pt"
"$BIN" eval --checkpoint "$ckpt" --data "$OUT/data" --preset synthetic --device "$DEVICE" \
  --perturbations configs/perturbations/synthetic_t50cm_r5deg.csv --out "$OUT/eval"
t3=$(date +%s)
echo "demo: [4/5] report -> $OUT/report.md" >&2
{
  echo "# calibformer demo report"
  echo
  echo "Synthetic KITTI-layout data ($SEQUENCES sequences x $FRAMES frames, seed 2024), model"
  echo "\`configs/cpu.yaml\` trained for up to $MINUTES minutes on $DEVICE, evaluated on the"
  echo "held-out sequence with the deviations of \`configs/perturbations/synthetic_t50cm_r5deg.csv\`"
  echo "(+-0.5 m, +-5 deg). This is a tiny fraction of the paper's ~2x10^7 training samples: train"
  echo "longer with \`DEMO_TRAIN_MINUTES=60 DEMO_RESUME=1 make demo\`."
  echo
  cat "$OUT/eval/table.md"
  echo
  echo "## Training"
  echo '```json'
  cat "$OUT/train_summary.json"
  echo '```'
  echo
  echo "![loss curve](run/curves.png)"
  echo
  echo "## Overlays (miscalibrated input | prediction | ground truth)"
  for f in "$OUT"/eval/overlay_*.png; do [ -f "$f" ] && echo "![overlay](eval/$(basename "$f"))"; done
  echo
  echo "## Timing on this machine"
  echo "- synthetic data: $((t1 - t0)) s; training: $((t2 - t1)) s; evaluation: $((t3 - t2)) s"
  echo "- per-frame latency (ms) is in \`eval/metrics.json\` (\`latency_ms\`)"
} > "$OUT/report.md.tmp"
mv "$OUT/report.md.tmp" "$OUT/report.md"
echo "demo: done in $(( $(date +%s) - t0 )) s; open $OUT/report.md" >&2
