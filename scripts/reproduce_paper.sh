#!/usr/bin/env bash
# Reproduces the paper's Tables I-IV: trains every model and evaluates it with the fixed test
# deviations of configs/perturbations/, then collects the table.md files into runs/paper/tables.md.
#
# Needs a KITTI odometry root (sequences/00..21 with image_2, velodyne, calib.txt), a KITTI raw
# root with the 2011_09_26 *_sync drives (Table IV) and a CUDA GPU. Training is resumable: rerun
# the script after an interruption and every finished model is skipped.
#
# Usage: scripts/reproduce_paper.sh KITTI_ODOMETRY_ROOT KITTI_RAW_ROOT [BUILD_DIR]
#   env: DEVICE (cuda), RUNS (runs/paper), MAX_MINUTES (0 = no limit per training), THREADS (8),
#        TRAIN_FLAGS / EVAL_FLAGS (extra flags for every `calibformer train` / `eval`, split on
#        spaces: e.g. TRAIN_FLAGS="--set train.batch_size=64" for a smaller GPU). The test
#        ReproducePaperScript runs it end to end this way on tiny KITTI-layout data.
# Output: RUNS/<model>/ (checkpoints, logs), RUNS/eval/<table row>/ (eval reports) and
# RUNS/tables.md (`calibformer tables`: Tables I-IV, the paper's rows next to ours).
set -euo pipefail

KITTI=${1:?usage: $0 KITTI_ODOMETRY_ROOT KITTI_RAW_ROOT [BUILD_DIR]}
RAW=${2:?usage: $0 KITTI_ODOMETRY_ROOT KITTI_RAW_ROOT [BUILD_DIR]}
BUILD=${3:-build}
CLI="$BUILD/bin/calibformer"
DEVICE=${DEVICE:-cuda}
RUNS=${RUNS:-runs/paper}
MAX_MINUTES=${MAX_MINUTES:-0}
THREADS=${THREADS:-8}
read -r -a TRAIN_EXTRA <<< "${TRAIN_FLAGS:-}"
read -r -a EVAL_EXTRA <<< "${EVAL_FLAGS:-}"
P=configs/perturbations

[[ -x "$CLI" ]] || { echo "build calibformer first: $CLI not found" >&2; exit 1; }
mkdir -p "$RUNS"

# train NAME CONFIG [--set key=value ...]: trains (or resumes) into RUNS/NAME.
train() {
  local name=$1 config=$2
  shift 2
  local limit=()
  [[ "$MAX_MINUTES" != 0 ]] && limit=(--max-minutes "$MAX_MINUTES")
  "$CLI" train --config "$config" --data "$KITTI" --preset paper --out "$RUNS/$name" \
    --device "$DEVICE" --threads "$THREADS" --resume "${limit[@]}" "$@" "${TRAIN_EXTRA[@]}"
}

# evaluate NAME OUT PERTURBATIONS T_CM R_DEG [extra eval flags...]
evaluate() {
  local name=$1 out=$2 csv=$3 t=$4 r=$5
  shift 5
  "$CLI" eval --checkpoint "$RUNS/$name/best.pt" --data "$KITTI" --preset paper --split test \
    --perturbations "$csv" --max-t-cm "$t" --max-r-deg "$r" --device "$DEVICE" \
    --threads "$THREADS" --batch-size 1 --out "$RUNS/$out" "$@" "${EVAL_EXTRA[@]}"
}

checkpoint_of() {  # best.pt when validation ran, else last.pt
  [[ -f "$RUNS/$1/best.pt" ]] || cp "$RUNS/$1/last.pt" "$RUNS/$1/best.pt"
}

# --- Table I: both deviation settings on KITTI odometry sequence 00 ---
train dev05 configs/paper.yaml
train dev025 configs/paper.yaml --set data.max_translation_m=0.25 --set data.max_rotation_deg=10
checkpoint_of dev05
checkpoint_of dev025
evaluate dev05 eval/table1_dev05 "$P/kitti00_t50cm_r5deg.csv" 50 5
evaluate dev025 eval/table1_dev025 "$P/kitti00_t25cm_r10deg.csv" 25 10

# --- Table II (ablation) and Table III (upsampling rates), (+-0.5 m, +-5 deg), with latency ---
# all_modules and rate4 are the paper config itself: reuse dev05.
for cfg in wo_multi_head wo_swin wo_transformer rate1 rate2 rate8; do
  train "$cfg" "configs/ablation/$cfg.yaml"
  checkpoint_of "$cfg"
  evaluate "$cfg" "eval/ablation_$cfg" "$P/kitti00_t50cm_r5deg.csv" 50 5
done

# --- Table IV: generalisation to KITTI raw 2011_09_26 (all drives but 0067), model of dev05 ---
"$CLI" eval --checkpoint "$RUNS/dev05/best.pt" --data "$RAW" --preset raw --split test \
  --perturbations "$P/kitti_raw_2011_09_26_t50cm_r5deg.csv" --max-t-cm 50 --max-r-deg 5 \
  --device "$DEVICE" --threads "$THREADS" --batch-size 1 --out "$RUNS/eval/table4_raw" \
  "${EVAL_EXTRA[@]}"

# --- Collect the tables (the paper's layout, its rows next to ours) ---
"$CLI" tables --eval-dir "$RUNS/eval" --out "$RUNS/tables.md"
echo "tables collected in $RUNS/tables.md"
