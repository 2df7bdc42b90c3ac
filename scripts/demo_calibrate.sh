#!/usr/bin/env bash
# Part of `make demo`: `calibformer calibrate` with the shipped generalist (models/generalist.pt,
# docs/models.md; DEMO_CALIBRATE_CHECKPOINT=demo/run/best.pt uses the demo's own short training
# run instead), appended to demo/report.md:
#   1. three held-out synthetic drives (new scenes and mounts), each from one fixed deviation of
#      +-25 cm / +-2.5 deg;
#   2. one held-out drive whose mount lies outside the training spread (camera 20 cm higher and
#      pitched 3 deg further down: configs/mounts/held_out_high_pitched.json);
#   3. the real KITTI-360 sequence in ../shared/realdata from +-10 cm / +-1 deg (skipped with a
#      note when the shared data is not there).
# Each row shows the start, the network (plain mean of the frames), the fused, the refined (from
# the fused estimate and, when the network was taken, from the start too) and the result's
# errors, from the run's result.json.
set -euo pipefail
BIN=${1:-build/bin/calibformer}
SHARED=${2:-../shared}
OUT=${DEMO_OUT:-demo}
DEVICE=${DEMO_DEVICE:-cpu}
network=()  # no --checkpoint: calibrate uses the shipped model and says so in result.json
if [ -n "${DEMO_CALIBRATE_CHECKPOINT:-}" ]; then network=(--checkpoint "$DEMO_CALIBRATE_CHECKPOINT"); fi
model_label="the shipped generalist (\`models/generalist.pt\`, docs/models.md)"
[ -n "${DEMO_CALIBRATE_CHECKPOINT:-}" ] && model_label="\`$DEMO_CALIBRATE_CHECKPOINT\`"
t0=$(date +%s)
echo "demo: [5/5] calibrate: held-out synthetic drives, a held-out mount, KITTI-360" >&2
"$BIN" synth --out "$OUT/heldout" --sequences 3 --frames 20 --seed 7 --quiet
"$BIN" synth --out "$OUT/heldout_mount" --sequences 1 --frames 20 --seed 8 --quiet \
  --mount configs/mounts/held_out_high_pitched.json

# errors "<stage>": "L2 cm / geodesic deg" of a stage in result.json, and of the result
# ("result", from errors_after), as "name=...;" cells ("-" when absent).
row() {  # row LABEL DIR
  local json="$2/result.json"
  local cells
  cells=$(awk -v RS='"name": "' '
      function errors(text,   s, l2, geo) {
        l2 = ""; geo = "";
        if (match(text, /"errors(_after)?": \{[^}]*"l2_mean": [-0-9.e]+/)) {
          s = substr(text, RSTART, RLENGTH); sub(/.*"l2_mean": /, "", s); l2 = s }
        if (match(text, /"rotation_deg": \{[^}]*"geodesic_mean": [-0-9.e]+/)) {
          s = substr(text, RSTART, RLENGTH); sub(/.*"geodesic_mean": /, "", s); geo = s }
        return sprintf("%.2f cm / %.3f deg", l2, geo) }
      NR == 1 { i = index($0, "\"errors_after\""); if (i) printf "result=%s;", errors(substr($0, i)) }
      NR > 1 { split($0, a, "\""); name = a[1]
               # a lone refinement that started from the start is listed as one from the start
               if (name == "refine" && $0 ~ /"origin": "start"/) name = "refine from start"
               printf "%s=%s;", name, errors($0) }' "$json")
  stage() { echo "$cells" | tr ';' '\n' | grep "^$1=" | cut -d= -f2 || true; }
  local from_start
  from_start=$(stage 'refine from start')
  local kept="yes"
  grep -q '"kept_start": false' "$json" && kept="no"
  echo "| $1 | $(stage start) | $(stage 'network 1') | $(stage 'fusion 1') | ${fused_refined:--} |" \
    "${from_start:--} | **$(stage result)** | $kept |"
}

calibrate() {  # calibrate OUTDIR ARGS...
  local dir="$1"; shift
  "$BIN" calibrate "${network[@]}" --device "$DEVICE" --out "$dir" --force "$@" 2>"$dir.log"
}

rows=()
for s in 00 01 02; do
  calibrate "$OUT/calibrate_heldout_$s" --sequence "$OUT/heldout/sequences/$s" \
    --perturb-t-cm 25 --perturb-r-deg 2.5 --seed "1$s" --deskew off
  rows+=("$(row "synthetic drive $s, +-25 cm / +-2.5 deg" "$OUT/calibrate_heldout_$s")")
done
calibrate "$OUT/calibrate_mount" --sequence "$OUT/heldout_mount/sequences/00" \
  --perturb-t-cm 25 --perturb-r-deg 2.5 --seed 5 --deskew off
rows+=("$(row "held-out mount, +-25 cm / +-2.5 deg" "$OUT/calibrate_mount")")
real="$SHARED/realdata/kitti360_seq_3030-3049/sequences/00"
if [ -d "$real" ]; then
  calibrate "$OUT/calibrate_kitti360" --sequence "$real" --perturb-t-cm 10 --perturb-r-deg 1 \
    --seed 1
  rows+=("$(row "KITTI-360 (real, 20 frames), +-10 cm / +-1 deg" "$OUT/calibrate_kitti360")")
else
  echo "demo: $real not found; skipping KITTI-360" >&2
fi
t1=$(date +%s)
{
  echo
  echo "## Calibration (\`calibformer calibrate\`, docs/calibrate.md)"
  echo
  echo "Network: $model_label, not the short training run above, which shows training only."
  echo "It is the only network stage, then fusion over the frames and the"
  echo "geometric refinement. Errors are the L2 translation and the geodesic rotation against the"
  echo "truth; a stage whose alignment score is worse than the one before it is not taken, and when"
  echo "the network's estimate is taken the refinement also runs from the start, the better-scoring"
  echo "of the two refined estimates going on. A network trained for two hours on a CPU is far"
  echo "from the paper's (docs/experiments/network_generalist.md): the refinement does the work, and"
  echo "the score, not the truth, decides which estimate goes on."
  echo
  echo "| drive, start | start | network | fused | refined from the fused estimate | refined from the start | result | start kept |"
  echo "|---|---|---|---|---|---|---|---|"
  for r in "${rows[@]}"; do echo "$r"; done
  echo
  for d in calibrate_heldout_00 calibrate_mount calibrate_kitti360; do
    [ -f "$OUT/$d/overlay_result.png" ] || continue
    echo "![$d start]($d/overlay_start.png)"
    echo "![$d result]($d/overlay_result.png)"
    echo
  done
  echo "Calibration time: $((t1 - t0)) s for the runs above (stage tables in \`calibrate_*/report.md\`)."
} >> "$OUT/report.md"
echo "demo: calibrate rows added to $OUT/report.md in $((t1 - t0)) s" >&2
