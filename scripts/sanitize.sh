#!/usr/bin/env bash
# ASan + UBSan build and run (docs/reliability.md).
#   scripts/sanitize.sh all      - every unit and integration test (make sanitize)
#   scripts/sanitize.sh parsers  - the parser unit tests only (make sanitize-parsers; CI)
set -euo pipefail
cd "$(dirname "$0")/.."
mode=${1:-all}
build=${SAN_DIR:-build-sanitize}
shared=${SHARED_DIR:-$(cd .. && pwd)/shared}
jobs=${JOBS:-$(nproc)}
generator=()
command -v ninja >/dev/null 2>&1 && generator=(-G Ninja)
supp="$PWD/scripts/sanitizers"
# halt_on_error: a report fails the test that caused it. LibTorch's own needs are in the
# suppression files, each with its reason.
export ASAN_OPTIONS="halt_on_error=1:abort_on_error=0:detect_leaks=1:detect_stack_use_after_return=0:strict_string_checks=0:allocator_may_return_null=1"
export LSAN_OPTIONS="suppressions=$supp/lsan.supp:print_suppressions=0"
export UBSAN_OPTIONS="halt_on_error=1:print_stacktrace=1:suppressions=$supp/ubsan.supp"
start=$(date +%s)
# The parser tests build on the torch-free modules alone (CALIBFORMER_WITH_TORCH=OFF).
with_torch=ON
if [ "$mode" = parsers ]; then with_torch=OFF; build=${SAN_DIR:-build-sanitize-parsers}; fi
cmake -S . -B "$build" "${generator[@]}" -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g1" -DCALIBFORMER_SANITIZE=ON \
  -DCALIBFORMER_WITH_TORCH=$with_torch -DCALIBFORMER_SHARED_DIR="$shared" >/dev/null
case "$mode" in
  parsers)
    targets=(io_tests config_tests fuzz_replay_tests camera_tests)
    cmake --build "$build" -j "$jobs" --target "${targets[@]}"
    built=$(date +%s)
    for t in "${targets[@]}"; do
      echo "sanitize: $t" >&2
      (cd "$build/tests" && "./$t" --gtest_brief=1)
    done
    ;;
  all)
    cmake --build "$build" -j "$jobs"
    built=$(date +%s)
    (cd "$build" && ctest -j "$jobs" -L 'unit|integration' --output-on-failure --timeout 1800)
    ;;
  *) echo "sanitize.sh: unknown mode '$mode' (all | parsers)" >&2; exit 2 ;;
esac
end=$(date +%s)
echo "sanitize ($mode): build $((built - start)) s, tests $((end - built)) s" >&2
