# calibformer: the two entry points of the README, plus helpers.
#   make demo  - set up, build, and run the main job on the embedded default data
#   make test  - set up, build, and run the test suite (all labels but gpu), then the parser
#                tests under the sanitizers
BUILD_DIR ?= build
NOTORCH_DIR ?= build-notorch
BUILD_TYPE ?= Release
JOBS ?= $(shell nproc)
SHARED_DIR ?= $(abspath $(CURDIR)/../shared)
CMAKE_ARGS ?=
GENERATOR = $(shell command -v ninja >/dev/null 2>&1 && echo "-G Ninja")
BIN := $(BUILD_DIR)/bin/calibformer
FUZZ_SECONDS ?= 60

.PHONY: all setup configure build build-notorch test demo bench fuzz clean

all: build

setup:
	@bash scripts/setup.sh

$(BUILD_DIR)/CMakeCache.txt:
	@cmake -S . -B $(BUILD_DIR) $(GENERATOR) -DCMAKE_BUILD_TYPE=$(BUILD_TYPE) \
	  -DCALIBFORMER_SHARED_DIR=$(SHARED_DIR) $(CMAKE_ARGS) >/dev/null

configure: setup $(BUILD_DIR)/CMakeCache.txt

build: configure
	@start=$$(date +%s); cmake --build $(BUILD_DIR) -j $(JOBS); \
	  echo "build: $$(( $$(date +%s) - start )) s" >&2

# The torch-free geometric core alone (CALIBFORMER_WITH_TORCH=OFF): its own build folder, so that
# it stays buildable without LibTorch.
build-notorch: setup
	@cmake -S . -B $(NOTORCH_DIR) $(GENERATOR) -DCMAKE_BUILD_TYPE=$(BUILD_TYPE) \
	  -DCALIBFORMER_WITH_TORCH=OFF -DCALIBFORMER_SHARED_DIR=$(SHARED_DIR) $(CMAKE_ARGS) >/dev/null
	@start=$$(date +%s); cmake --build $(NOTORCH_DIR) -j $(JOBS); \
	  echo "build (torch-free): $$(( $$(date +%s) - start )) s" >&2

# The torch-free build and its tests (every test that needs no LibTorch), then the full build
# and the tests that need LibTorch, then the parser tests under ASan + UBSan (torch-free).
test: build-notorch build
	@cd $(NOTORCH_DIR) && ctest -j $(JOBS) -LE gpu --output-on-failure --timeout 600
	@cd $(BUILD_DIR) && ctest -j $(JOBS) -L torch -LE gpu --output-on-failure --timeout 600
	@SHARED_DIR=$(SHARED_DIR) JOBS=$(JOBS) bash scripts/sanitize.sh parsers

# The demo builds only the command it runs (no test executables).
demo: configure
	@start=$$(date +%s); cmake --build $(BUILD_DIR) -j $(JOBS) --target calibformer; \
	  echo "build (calibformer only): $$(( $$(date +%s) - start )) s" >&2
	@bash scripts/demo.sh $(BIN)
	@bash scripts/demo_real_overlay.sh $(BIN) $(SHARED_DIR)
	@bash scripts/demo_calibrate.sh $(BIN) $(SHARED_DIR)

# ASan + UBSan (docs/reliability.md): every unit and integration test, or the parser tests only.
sanitize: setup
	@SHARED_DIR=$(SHARED_DIR) JOBS=$(JOBS) bash scripts/sanitize.sh all

sanitize-parsers: setup
	@SHARED_DIR=$(SHARED_DIR) JOBS=$(JOBS) bash scripts/sanitize.sh parsers

bench: setup
	@cmake -S . -B $(BUILD_DIR) -DCALIBFORMER_BUILD_BENCHMARKS=ON >/dev/null
	@cmake --build $(BUILD_DIR) -j $(JOBS)
	@bash scripts/run_benchmarks.sh $(BUILD_DIR)

# Fuzzing (issue 18): clang-14 + libFuzzer build in build-fuzz, each target FUZZ_SECONDS.
fuzz: setup
	@FUZZ_SECONDS=$(FUZZ_SECONDS) SHARED_DIR=$(SHARED_DIR) JOBS=$(JOBS) bash scripts/fuzz.sh

clean:
	rm -rf $(BUILD_DIR)
