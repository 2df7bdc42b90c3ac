#!/usr/bin/env bash
# End-to-end check of scripts/reproduce_paper.sh on tiny KITTI-layout data, CPU, tiny model:
# every stage runs (9 trainings, 9 evaluations with the shipped KITTI perturbation files, the
# raw preset, `calibformer tables`), tables.md has a measured row for every row of Tables I-IV,
# and a second run skips the finished trainings.
#
# Usage: reproduce_paper_test.sh CALIBFORMER_BINARY SOURCE_DIR SHARED_DIR
set -euo pipefail
CLI=$(realpath "$1")
SRC=$(realpath "$2")
SHARED=$(realpath "$3")
WORK=$(mktemp -d "${TMPDIR:-/tmp}/reproduce_paper_test.XXXXXX")
trap 'rm -rf "$WORK"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }

# The script wants BUILD_DIR/bin/calibformer.
mkdir -p "$WORK/build/bin"
ln -s "$CLI" "$WORK/build/bin/calibformer"

# KITTI odometry layout: sequences 00-21, two frames each (the paper preset: test 00, train and
# validation from 01-21).
"$CLI" synth --out "$WORK/odometry" --sequences 22 --frames 2 --seed 3 --width 620 --height 188 \
  --quiet --threads 2 >/dev/null

# KITTI raw layout: one 2011_09_26 drive (plus the excluded 0067) from the real frame in
# SHARED/realdata, linked, not copied.
REAL="$SHARED/realdata/kitti_raw_2011_09_26_000000"
[[ -f "$REAL/000000.bin" ]] || fail "real KITTI raw frame not found in $REAL"
DAY="$WORK/raw/2011_09_26"
for drive in 0001 0067; do
  mkdir -p "$DAY/2011_09_26_drive_${drive}_sync/image_02/data" \
           "$DAY/2011_09_26_drive_${drive}_sync/velodyne_points/data"
  ln -s "$REAL/000000.png" "$DAY/2011_09_26_drive_${drive}_sync/image_02/data/0000000000.png"
  ln -s "$REAL/000000.bin" "$DAY/2011_09_26_drive_${drive}_sync/velodyne_points/data/0000000000.bin"
done
for f in calib_cam_to_cam.txt calib_velo_to_cam.txt calib_imu_to_velo.txt; do
  ln -s "$REAL/$f" "$DAY/$f"
done

# configs/tiny.yaml's sizes over every config of the script (256x128 so that the stride-32
# ablation still has a 8x4 map for the 4x4 Swin window), two steps each.
TINY="--max-steps 2 --set train.batch_size=2 --set train.num_workers=1
 --set input.net_width=256 --set input.net_height=128 --set model.d_model=32
 --set model.backbone.widths=[8,16,32,64] --set model.dla.out_channels=16
 --set model.correlation.num_heads=2 --set model.correlation.head_dim=8
 --set model.correlation.max_displacement=2 --set model.dense.num_layers=2
 --set model.dense.growth_rate=16 --set model.swin.num_heads=2 --set model.swin.window_size=4
 --set model.decoder.num_layers=2 --set model.decoder.num_heads=2 --set model.decoder.ffn_dim=64
 --set model.decoder.pos_hidden=16 --set model.head.hidden_dim=32 --set loss.num_points=256"
export TRAIN_FLAGS=$(echo $TINY)
export EVAL_FLAGS="--overlays 1"
export DEVICE=cpu THREADS=2 RUNS="$WORK/runs"

cd "$SRC"
bash scripts/reproduce_paper.sh "$WORK/odometry" "$WORK/raw" "$WORK/build" > "$WORK/run1.log" 2>&1 ||
  { tail -40 "$WORK/run1.log" >&2; fail "reproduce_paper.sh exited non-zero"; }

T="$RUNS/tables.md"
[[ -f "$T" ]] || fail "no $T"
for name in table1_dev025 table1_dev05 ablation_wo_multi_head ablation_wo_swin \
            ablation_wo_transformer ablation_rate1 ablation_rate2 ablation_rate8 table4_raw; do
  [[ -f "$RUNS/eval/$name/metrics.json" ]] || fail "no eval/$name/metrics.json"
  grep -q -- "- .*: $name/metrics.json (" "$T" || fail "tables.md does not list $name"
done
grep -q "not measured" "$T" && fail "tables.md has rows that were not measured"
# 2 rows per half of Table I, 5 + 4 of Tables II-III, 1 of Table IV.
n=$(grep -c "This reproduction\|, this reproduction" "$T")
[[ "$n" == 12 ]] || fail "expected 12 measured rows in tables.md, found $n"
grep -q "KITTI raw 2011_09_26: table4_raw/metrics.json (1 frames" "$T" ||
  fail "Table IV should read the one raw frame (drive 0067 excluded)"
grep -q '"frames": 2,' "$RUNS/eval/table1_dev05/metrics.json" ||
  fail "Table I should read the 2 frames of sequence 00"

# A second run skips every finished training (same checkpoints) and rewrites the tables.
sum1=$(md5sum "$RUNS"/*/last.pt | sort)
bash scripts/reproduce_paper.sh "$WORK/odometry" "$WORK/raw" "$WORK/build" > "$WORK/run2.log" 2>&1 ||
  { tail -40 "$WORK/run2.log" >&2; fail "second run exited non-zero"; }
sum2=$(md5sum "$RUNS"/*/last.pt | sort)
[[ "$sum1" == "$sum2" ]] || fail "the second run changed finished checkpoints"
echo "reproduce_paper.sh: 9 models, 9 evaluations, tables.md complete; rerun skipped training"
