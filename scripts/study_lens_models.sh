#!/usr/bin/env bash
# Study: the refinement through each lens model on synthetic held-out drives
# (docs/experiments/lens_models_study.md). For every model it renders DRIVES drives of FRAMES
# frames (the same streets for every model: one seed), starts each drive from a deviation drawn
# per axis from +-T cm / +-R deg (seed = drive index), refines with `--deskew off` (the synthetic
# scans are instantaneous) and prints, per model: the Mean of the paper's format (mean of the
# per-axis means), the success rate (L2 < 2 cm and geodesic < 0.1 deg, as docs/refine.md) and the
# median refinement time.
#   scripts/study_lens_models.sh BIN OUT [DRIVES=20] [FRAMES=20] [T_CM=25] [R_DEG=2.5] [MODELS]
# BIN: a calibformer binary (the torch-free build's is enough). Needs python3 for the table.
set -euo pipefail
bin=${1:?usage: study_lens_models.sh BIN OUT [DRIVES] [FRAMES] [T_CM] [R_DEG] [MODELS]}
out=${2:?usage: study_lens_models.sh BIN OUT [DRIVES] [FRAMES] [T_CM] [R_DEG] [MODELS]}
drives=${3:-20}
frames=${4:-20}
t_cm=${5:-25}
r_deg=${6:-2.5}
models=${7:-pinhole radtan equidistant omni double_sphere}
threads=$(nproc)
mkdir -p "$out"

for model in $models; do
  data=$out/$model/data
  "$bin" synth --camera-model "$model" --sequences "$drives" --frames "$frames" --seed 7 \
      --out "$data" --quiet --threads "$threads" >/dev/null
  for ((d = 0; d < drives; ++d)); do
    seq=$data/sequences/$(printf '%02d' "$d")
    calib=$seq/calib.txt
    [ -f "$seq/camchain.yaml" ] && calib=$seq/camchain.yaml
    run=$out/$model/refine_$d
    [ -f "$run/result.json" ] && continue  # resumable
    "$bin" refine --sequence "$seq" --calib "$calib" --perturb-t-cm "$t_cm" \
        --perturb-r-deg "$r_deg" --seed "$d" --deskew off --threads "$threads" \
        --out "$run" --force 2>/dev/null
  done
done

python3 - "$out" "$models" <<'EOF'
import json, statistics, sys
from pathlib import Path
out, models = Path(sys.argv[1]), sys.argv[2].split()
print("| model | drives | Mean [cm] | Mean [deg] | success | L2 median [cm] | geodesic median [deg] | refine median [s] |")
print("|---|---|---|---|---|---|---|---|")
for m in models:
    runs = sorted((out / m).glob("refine_*/result.json"))
    if not runs:
        continue
    tx, ty, tz, rx, ry, rz, l2, geo, secs, ok = [], [], [], [], [], [], [], [], [], 0
    for r in runs:
        j = json.loads(r.read_text())
        e = j["errors_after"]
        t, rot = e["translation_cm"], e["rotation_deg"]
        tx.append(t["x"]); ty.append(t["y"]); tz.append(t["z"])
        rx.append(rot["roll"]); ry.append(rot["pitch"]); rz.append(rot["yaw"])
        l2.append(t["l2_mean"]); geo.append(rot["geodesic_mean"])
        secs.append(j["timings_s"]["total"])
        ok += t["l2_mean"] < 2.0 and rot["geodesic_mean"] < 0.1
    mean = lambda a, b, c: (statistics.mean(a) + statistics.mean(b) + statistics.mean(c)) / 3
    print(f"| {m} | {len(runs)} | {mean(tx, ty, tz):.3f} | {mean(rx, ry, rz):.4f} | "
          f"{100 * ok / len(runs):.0f} % | {statistics.median(l2):.3f} | "
          f"{statistics.median(geo):.4f} | {statistics.median(secs):.1f} |")
EOF
