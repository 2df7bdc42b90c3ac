#!/usr/bin/env bash
# Study: the pair check and the joint fit of a rig (docs/experiments/rig_joint_fit.md). Renders
# DRIVES synthetic drives of FRAMES frames with the front pinhole and the rig cameras RIG (each
# NAME:MODEL:YAW_DEG[:BASELINE_M], as `synth --rig-camera`), refines every drive with `--rig
# --fit-pairs` from a deviation drawn per axis from +-T cm / +-R deg (seed = the drive's index,
# plus the camera's index), and prints per camera the mean L2 / geodesic error of its own
# estimate and of the joint fit, and per pair the implied relative pose's distance from the
# known one.
#   scripts/study_rig_fit.sh BIN OUT DRIVES FRAMES T_CM R_DEG RIG...
# BIN: a calibformer binary (the torch-free build's is enough). Needs python3 for the table.
set -euo pipefail
bin=${1:?usage: study_rig_fit.sh BIN OUT DRIVES FRAMES T_CM R_DEG RIG...}
out=${2:?usage}
drives=${3:?usage}
frames=${4:?usage}
t_cm=${5:?usage}
r_deg=${6:?usage}
shift 6
rig_args=()
for camera in "$@"; do rig_args+=(--rig-camera "$camera"); done
threads=$(nproc)
mkdir -p "$out"

"$bin" synth --sequences "$drives" --frames "$frames" --seed 11 "${rig_args[@]}" \
    --out "$out/data" --quiet --threads "$threads" >/dev/null
for ((d = 0; d < drives; ++d)); do
  run=$out/refine_$d
  [ -f "$run/result.json" ] && continue  # resumable
  "$bin" refine --rig "$out/data/sequences/$(printf '%02d' "$d")/rig.yaml" --fit-pairs \
      --perturb-t-cm "$t_cm" --perturb-r-deg "$r_deg" --seed "$d" --deskew off \
      --threads "$threads" --out "$run" --force 2>/dev/null
done

python3 - "$out" <<'EOF'
import json, statistics, sys
from pathlib import Path
runs = [json.loads(p.read_text()) for p in sorted(Path(sys.argv[1]).glob("refine_*/result.json"))]
mean = statistics.mean
print(f"{len(runs)} drives\n")
print("| camera | own L2 [cm] | own geodesic [deg] | joint L2 [cm] | joint geodesic [deg] "
      "| rig.yaml L2 [cm] | rig.yaml geodesic [deg] |")
print("|---|---|---|---|---|---|---|")
for i, cam in enumerate(runs[0]["cameras"]):
    own = [r["cameras"][i]["errors"] for r in runs]
    joint = [r["joint_fit"]["cameras"][i]["errors"] for r in runs]
    # rig.yaml holds the joint fit where its group was consistent, else the camera's own.
    written = [j if r["joint_fit"]["cameras"][i]["taken"] else o
               for r, o, j in zip(runs, own, joint)]
    cells = [f"{mean(e['result_translation_cm'] for e in x):.3f} | "
             f"{mean(e['result_rotation_deg'] for e in x):.4f}" for x in (own, joint, written)]
    print(f"| {cam['name']} | " + " | ".join(cells) + " |")
print("\n| pair | rotation mean [deg] | rotation max [deg] | translation mean [cm] | translation max [cm] |")
print("|---|---|---|---|---|")
for k, pair in enumerate(runs[0]["pairs"]):
    rot = [r["pairs"][k]["rotation_deg"] for r in runs]
    tr = [r["pairs"][k]["translation_cm"] for r in runs]
    print(f"| {pair['from']} -> {pair['to']} | {mean(rot):.4f} | {max(rot):.4f} | "
          f"{mean(tr):.3f} | {max(tr):.3f} |")
groups = [g for r in runs for g in r["joint_fit"]["groups"]]
print(f"\nconsistent groups: {sum(g['consistent'] for g in groups)} of {len(groups)}; "
      f"chi2 median {statistics.median(g['chi2'] for g in groups):.1f} "
      f"(limit {groups[0]['chi2_limit']:.1f})")
print(f"rig wall time median: {statistics.median(r['timings_s']['total'] for r in runs):.1f} s")
EOF
