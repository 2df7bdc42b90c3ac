#!/usr/bin/env bash
# Builds the seed corpus of the fuzz targets from real files: the test fixtures,
# configs/ and the read-only real data (SHARED_DIR/realdata, see its SOURCES.md). Nothing is
# copied into the repository: the seeds go to OUT/<target>/, named by content hash (so
# identical files collapse). Big files are cut: scans to 65520 bytes (a multiple of both the
# KITTI 16-byte and the nuScenes 20-byte record), PNGs to their first 4 KiB (the header).
#   scripts/fuzz_seeds.sh [OUT] [SHARED_DIR]
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
out=${1:-$root/build-fuzz/seeds}
shared=${2:-${SHARED_DIR:-$root/../shared}}
real=$shared/realdata
sep=$'\n====\n'  # calibformer::fuzz::kFileSeparator

# seed TARGET < bytes: stores stdin as OUT/TARGET/<sha1>.
seed() {
  local tmp
  tmp=$(mktemp)
  cat >"$tmp"
  mkdir -p "$out/$1"
  mv "$tmp" "$out/$1/$(sha1sum "$tmp" | cut -c1-16)"
}
# seed_files TARGET FILE...: one seed per existing file.
seed_files() {
  local target=$1 f
  shift
  for f in "$@"; do
    if [ -f "$f" ]; then seed "$target" <"$f"; fi
  done
}

rm -rf "$out"
mkdir -p "$out"
if [ ! -d "$real" ]; then
  echo "fuzz_seeds: no $real; seeding from the repository only" >&2
fi
shopt -s nullglob globstar

# --- point-cloud files ---
seed_files point_cloud "$root"/tests/fixtures/clouds/*.pcd "$root"/tests/fixtures/clouds/*.ply

# --- camera files and rigs ---
seed_files camera_calib "$root"/tests/fixtures/calib/*.yaml "$root"/tests/fixtures/calib/*.yml \
    "$root"/tests/fixtures/calib/*.xml "$real"/kitti360_*/perspective.txt
seed_files rig "$root"/tests/fixtures/calib/*.yaml
printf 'cameras:\n  - name: front\n    images: image_2\n    model: equidistant\n    size: [640, 480]\n    intrinsics: [200, 200, 320, 240]\n    coeffs: [0.01, 0, 0, 0]\n    T_cam_lidar: [[0,-1,0,0],[0,0,-1,0],[1,0,0,0],[0,0,0,1]]\nlidar:\n  scans: velodyne\n  format: auto\n  elevation_offset_deg: 0\npairs:\n  - {from: front, to: front, T_to_from: [[1,0,0,0],[0,1,0,0],[0,0,1,0.5],[0,0,0,1]]}\n' | seed rig

# --- calibration ---
seed_files odometry_calib "$root"/tests/fixtures/kitti_odometry_*/calib.txt \
    "$real"/kitti360_*/sequences/*/calib.txt
seed_files object_calib "$real"/kitti_object_*/*.txt "$real"/*/calib_*derived*.txt
for d in "$real"/kitti_raw_*; do
  if [ -f "$d/calib_cam_to_cam.txt" ] && [ -f "$d/calib_velo_to_cam.txt" ]; then
    { cat "$d/calib_cam_to_cam.txt"; printf '%s' "$sep"; cat "$d/calib_velo_to_cam.txt"; } |
        seed raw_calib
    seed raw_calib <"$d/calib_cam_to_cam.txt"  # no separator: calib_velo_to_cam.txt missing
  fi
done
# Cross-format seeds: every calib file also seeds the other calib targets' corpora.
for f in "$out"/odometry_calib/* "$out"/object_calib/*; do
  seed raw_calib <"$f"
done

# --- scans: the start of a few full and reduced scans, and one tiny one ---
for f in "$real"/kitti_object_00000[01]/*.bin "$real"/kitti_object_000008_reduced/*.bin \
         "$real"/kitti_raw_*/*.bin "$real"/kitti360_*/sequences/*/velodyne/000000.bin; do
  head -c 65520 "$f" | seed velodyne
  head -c 320 "$f" | seed velodyne
done

# --- sequences: times.txt, and poses built from real 3x4 rows (the calib files' Tr) ---
seed_files poses_times "$real"/kitti360_*/sequences/*/times.txt
for f in "$root"/tests/fixtures/kitti_odometry_*/calib.txt \
         "$real"/kitti360_*/sequences/*/calib.txt; do
  sed -n 's/^\(P[0-3]\|Tr\): *//p' "$f" | seed poses_times
done

# --- deviations: the first rows of each committed CSV ---
for f in "$root"/configs/perturbations/*.csv; do
  head -n 12 "$f" | seed perturbations
done

# --- pose JSON ---
seed_files pose_json "$root"/configs/mounts/*.json

# --- configs: each one alone, and joined with its `base:` chain as a.yaml, b.yaml, c.yaml ---
# base_of FILE: the absolute path of FILE's base, or nothing.
base_of() {
  local b
  b=$(sed -n 's/^base: *//p' "$1" | head -n 1)
  if [ -n "$b" ]; then realpath -m "$(dirname "$1")/$b"; fi
}
for f in "$root"/configs/**/*.yaml; do
  seed config <"$f"
  chain=("$f")
  while [ ${#chain[@]} -lt 3 ]; do
    next=$(base_of "${chain[-1]}")
    if [ -z "$next" ] || [ ! -f "$next" ]; then break; fi
    chain+=("$next")
  done
  names=(b.yaml c.yaml)
  {
    for i in "${!chain[@]}"; do
      if [ "$i" -gt 0 ]; then printf '%s' "$sep"; fi
      if [ "$i" -lt $((${#chain[@]} - 1)) ]; then
        sed "s|^base: .*|base: ${names[$i]}|" "${chain[$i]}"
      else
        cat "${chain[$i]}"
      fi
    done
  } | seed config
done

# --- images: PNG headers (first 4 KiB) and two tiny complete PNGs ---
for f in "$real"/kitti_object_00000[01]/*.png "$real"/kitti_raw_*/*.png \
         "$real"/kitti360_*/sequences/*/image_2/000000.png; do
  head -c 4096 "$f" | seed image_header
done
if command -v python3 >/dev/null 2>&1; then
  for colour_type in 0 2; do  # greyscale, RGB
    python3 - "$colour_type" <<'EOF' | seed image_header
import struct, sys, zlib
ct = int(sys.argv[1]); w, h = 5, 3; channels = 1 if ct == 0 else 3
def chunk(kind, body):
    return struct.pack(">I", len(body)) + kind + body + struct.pack(">I", zlib.crc32(kind + body))
rows = b"".join(b"\0" + bytes((x * 40 + y * 7 + c) % 256 for x in range(w) for c in range(channels))
                for y in range(h))
ihdr = struct.pack(">IIBBBBB", w, h, 8, ct, 0, 0, 0)
sys.stdout.buffer.write(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) +
                        chunk(b"IDAT", zlib.compress(rows)) + chunk(b"IEND", b""))
EOF
  done
fi

# --- checkpoints: the LibTorch archive fixture, and small re-packs of its entries ---
fixture_pt="$root"/tests/fixtures/model/resnet18_outputs.pt
seed_files checkpoint "$fixture_pt"
if [ -f "$fixture_pt" ] && command -v python3 >/dev/null 2>&1; then
  # data.pkl + version only, then with the first tensor, plain and with zip64 records.
  for variant in small tensor zip64; do
    python3 - "$fixture_pt" "$variant" <<'EOF' | seed checkpoint
import io, sys, zipfile
src = zipfile.ZipFile(sys.argv[1]); variant = sys.argv[2]
names = [n for n in src.namelist() if n.endswith(("/data.pkl", "/version"))]
if variant != "small":
    names += [n for n in src.namelist() if n.endswith("/data/0")]
out = io.BytesIO()
with zipfile.ZipFile(out, "w", zipfile.ZIP_STORED) as dst:
    for n in names:
        with dst.open(zipfile.ZipInfo(n), "w", force_zip64=variant == "zip64") as f:
            f.write(src.read(n))
sys.stdout.buffer.write(out.getvalue())
EOF
  done
fi
# A checkpoint as train::save_checkpoint lays it out, from fuzz/make_checkpoint_seed (built with
# the fuzzers next to OUT): default config, and configs/tiny.yaml.
make_seed=$(dirname "$out")/fuzz/make_checkpoint_seed
if [ -x "$make_seed" ]; then
  for cfg in "" "$root/configs/tiny.yaml"; do
    tmp=$(mktemp)
    if "$make_seed" "$tmp" $cfg 2>/dev/null; then seed checkpoint <"$tmp"; fi
    rm -f "$tmp"
  done
fi

for d in "$out"/*/; do
  echo "fuzz_seeds: $(basename "$d"): $(find "$d" -type f | wc -l) seeds" >&2
done
