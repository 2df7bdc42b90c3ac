#!/usr/bin/env bash
# Builds and runs the libFuzzer targets (`make fuzz`). Configures FUZZ_BUILD_DIR with
# clang-14 and CALIBFORMER_BUILD_FUZZERS=ON, builds only the fuzz targets, makes the seed corpus
# (scripts/fuzz_seeds.sh) and runs each target for FUZZ_SECONDS on its persistent corpus
# BUILD_DIR/corpus/<target> (the seeds are read too), crash inputs going to
# BUILD_DIR/artifacts/<target>/; afterwards the corpus is merged down to the inputs that add
# coverage. Prints the executions and corpus size of each target and exits 1 when any target
# crashed (or did not run); a crash in third-party code listed in
# fuzz/known_third_party/<target>/signatures.txt is named as such.
# Environment: FUZZ_SECONDS (60), FUZZ_TARGETS (all), FUZZ_BUILD_DIR (build-fuzz), SHARED_DIR
# (../shared), JOBS (nproc), FUZZ_ARGS (more libFuzzer flags), FUZZ_SKIP_BUILD=1 (run the
# executables as they are).
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build=${FUZZ_BUILD_DIR:-$root/build-fuzz}
shared=${SHARED_DIR:-$root/../shared}
seconds=${FUZZ_SECONDS:-60}
jobs=${JOBS:-$(nproc)}
read -r -a targets <<<"${FUZZ_TARGETS:-odometry_calib object_calib raw_calib velodyne point_cloud \
poses_times perturbations pose_json config image_header camera_calib rig checkpoint}"
read -r -a extra <<<"${FUZZ_ARGS:-}"

# The dictionary of each target (fuzz/dict/), if any.
declare -A dict=(
  [odometry_calib]=kitti_calib [object_calib]=kitti_calib [raw_calib]=kitti_calib
  [poses_times]=numbers [perturbations]=csv [pose_json]=json [config]=config
  [image_header]=png [checkpoint]=checkpoint [camera_calib]=yaml [rig]=yaml
  [point_cloud]=point_cloud
)
# More flags of a target: LibTorch's zip reader (miniz) leaks on its error paths. The config
# target allocates much (yaml-cpp), ASan's allocation bookkeeping tops its profile, and in one
# long process its rate fell ~8x within an hour (1417 exec/s fresh, 175 on average over 3000 s on
# the same corpus), so it runs in fork mode (short jobs, each starting afresh).
declare -A flags=([checkpoint]=-detect_leaks=0 [config]=-fork=1)

if [ "${FUZZ_SKIP_BUILD:-0}" != 1 ]; then
  if [ ! -f "$build/CMakeCache.txt" ]; then
    cmake -S "$root" -B "$build" -G Ninja -DCMAKE_CXX_COMPILER=clang++-14 \
        -DCALIBFORMER_BUILD_FUZZERS=ON -DCALIBFORMER_BUILD_TESTS=OFF -DCALIBFORMER_BUILD_APPS=OFF \
        -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCALIBFORMER_SHARED_DIR="$shared" >/dev/null
  fi
  cmake --build "$build" -j "$jobs" --target $(printf 'fuzz_%s ' "${targets[@]}") \
      make_checkpoint_seed
fi
bash "$root/scripts/fuzz_seeds.sh" "$build/seeds" "$shared"

# The targets' scratch files live in one folder for this run (fuzz/targets/target_util.h).
scratch_base=/dev/shm
if [ ! -d "$scratch_base" ] || [ ! -w "$scratch_base" ]; then scratch_base=${TMPDIR:-/tmp}; fi
export CALIBFORMER_FUZZ_TMP
CALIBFORMER_FUZZ_TMP=$(mktemp -d "$scratch_base/calibformer_fuzz_run.XXXXXX")
trap 'rm -rf "$CALIBFORMER_FUZZ_TMP"' EXIT

failed=()
mkdir -p "$build/logs"
printf '%-16s %12s %10s %8s %s\n' target executions exec/s corpus result
for t in "${targets[@]}"; do
  corpus=$build/corpus/$t
  artifacts=$build/artifacts/$t
  log=$build/logs/$t.log
  mkdir -p "$corpus" "$artifacts" "$build/seeds/$t"
  args=(-max_total_time="$seconds" -rss_limit_mb=2048 -timeout=10 -print_final_stats=1
        -artifact_prefix="$artifacts/")
  if [ -n "${dict[$t]:-}" ]; then args+=(-dict="$root/fuzz/dict/${dict[$t]}.dict"); fi
  if [ -n "${flags[$t]:-}" ]; then args+=(${flags[$t]}); fi
  status=0
  "$build/fuzz/fuzz_$t" "${args[@]}" "${extra[@]}" "$corpus" "$build/seeds/$t" >"$log" 2>&1 ||
      status=$?
  execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -n 1)
  rate=$(sed -n 's/^stat::average_exec_per_sec: *//p' "$log" | tail -n 1)
  if [ -z "$execs" ]; then  # fork mode prints its totals as "#N: ... exec/s R ..." lines
    execs=$(grep -a -o '^#[0-9]*: ' "$log" | tail -n 1 | tr -dc '0-9')
    rate=$(grep -a -o 'exec/s [0-9]*' "$log" | tail -n 1 | tr -dc '0-9')
  fi
  result=ok
  if [ "$status" -ne 0 ]; then
    result="FAILED (exit $status; see $log and $artifacts/)"
    # A crash in third-party code that we know of (fuzz/known_third_party/<target>/) is named.
    sigs=$root/fuzz/known_third_party/$t/signatures.txt
    if [ -f "$sigs" ] && known=$(grep -v '^#' "$sigs" | grep -a -o -F -f - "$log" | head -n 1) &&
        [ -n "$known" ]; then
      result="FAILED: known third-party crash in $known (fuzz/known_third_party/$t/)"
    fi
    failed+=("$t")
  else
    # Keep the persistent corpus minimal: only the inputs that add coverage survive.
    rm -rf "$corpus.merge"
    mkdir -p "$corpus.merge"
    if "$build/fuzz/fuzz_$t" -merge=1 -rss_limit_mb=2048 -timeout=10 "$corpus.merge" "$corpus" \
        >"$build/logs/$t.merge.log" 2>&1; then
      rm -rf "$corpus"
      mv "$corpus.merge" "$corpus"
    else
      rm -rf "$corpus.merge"
    fi
  fi
  files=$(find "$corpus" -type f | wc -l)
  printf '%-16s %12s %10s %8s %s\n' "$t" "${execs:-?}" "${rate:-?}" "$files" "$result"
done
if [ ${#failed[@]} -gt 0 ]; then
  echo "fuzz: crashed: ${failed[*]} (add each fixed input to fuzz/regressions/<target>/)" >&2
  exit 1
fi
