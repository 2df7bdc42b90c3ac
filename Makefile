# calibformer: the two entry points of the README, plus helpers.
#   make demo  - set up, build, and run the main job on the embedded default data
#   make test  - set up, check the format, build, and run the test suite (all labels but gpu),
#                then the parser tests under the sanitizers
#   make test-fast - the unit tests alone, for the edit-compile loop
#   make calibformer - set up and build the command alone (build/bin/calibformer)
BUILD_DIR ?= build
NOTORCH_DIR ?= build-notorch
BUILD_TYPE ?= Release
JOBS ?= $(shell nproc)
SHARED_DIR ?= $(abspath $(CURDIR)/../shared)
CMAKE_ARGS ?=
BIN := $(BUILD_DIR)/bin/calibformer
FUZZ_SECONDS ?= 60
# CI's checks on our own code: warnings are errors (CALIBFORMER_WERROR), and both builds compile
# the benchmarks and studies (CALIBFORMER_BUILD_BENCHMARKS) so that they keep compiling.
TEST_CMAKE_ARGS ?= -DCALIBFORMER_WERROR=ON -DCALIBFORMER_BUILD_BENCHMARKS=ON
CONFIG_ARGS = -DCMAKE_BUILD_TYPE=$(BUILD_TYPE) -DCALIBFORMER_SHARED_DIR=$(SHARED_DIR) $(CMAKE_ARGS)

.PHONY: all setup configure build build-notorch calibformer test test-fast format-check format demo bench fuzz \
	sanitize sanitize-parsers clean

all: build

setup:
	@bash scripts/setup.sh

# configure_dir DIR EXTRA-ARGS: configures DIR, and configures it again whenever its arguments
# (build type, SHARED_DIR, CMAKE_ARGS, EXTRA-ARGS) differ from the ones it was configured with,
# which DIR/configure-args records. Ninja is looked for here, after setup has installed it; a
# folder already configured keeps its generator.
define configure_dir
	@args="$(CONFIG_ARGS) $(2)"; stamp="$(1)/configure-args"; \
	if [ ! -f "$(1)/CMakeCache.txt" ] || [ "$$(cat "$$stamp" 2>/dev/null)" != "$$args" ]; then \
	  gen=""; \
	  if [ ! -f "$(1)/CMakeCache.txt" ] && command -v ninja >/dev/null 2>&1; then gen="-G Ninja"; fi; \
	  echo "configure $(1): $$args" >&2; \
	  cmake -S . -B "$(1)" $$gen $$args >/dev/null && echo "$$args" > "$$stamp"; \
	fi
endef

# timed_build DIR LABEL EXTRA-ARGS: builds DIR, prints the time it took under LABEL, and exits
# with the build's own status.
define timed_build
	@start=$$(date +%s); cmake --build $(1) -j $(JOBS) $(3); \
	  rc=$$?; echo "$(2): $$(( $$(date +%s) - start )) s" >&2; exit $$rc
endef

configure: setup
	$(call configure_dir,$(BUILD_DIR),)

build: configure
	$(call timed_build,$(BUILD_DIR),build,)

# The torch-free geometric core alone (CALIBFORMER_WITH_TORCH=OFF): its own build folder, so that
# it stays buildable without LibTorch.
build-notorch: setup
	$(call configure_dir,$(NOTORCH_DIR),-DCALIBFORMER_WITH_TORCH=OFF)
	$(call timed_build,$(NOTORCH_DIR),build (torch-free),)

# The format check, the torch-free build and its tests (every test that needs no LibTorch), then
# the full build and the tests that need LibTorch, then the parser tests under ASan + UBSan
# (torch-free). Both builds include the benchmarks and studies. Warnings in our code are errors. Each test has the timeout of
# its label (cmake/CalibformerTesting.cmake).
test: setup format-check
	@$(MAKE) --no-print-directory build-notorch CMAKE_ARGS="$(CMAKE_ARGS) $(TEST_CMAKE_ARGS)"
	@cd $(NOTORCH_DIR) && ctest -j $(JOBS) -LE gpu --output-on-failure
	@$(MAKE) --no-print-directory build CMAKE_ARGS="$(CMAKE_ARGS) $(TEST_CMAKE_ARGS)"
	@cd $(BUILD_DIR) && ctest -j $(JOBS) -L torch -LE gpu --output-on-failure
	@SHARED_DIR=$(SHARED_DIR) JOBS=$(JOBS) bash scripts/sanitize.sh parsers

# The unit tests alone (no integration, slow or gpu label), torch-free and LibTorch, for the
# edit-compile loop: 77 s after a build on 2 cores.
test-fast: build-notorch build
	@start=$$(date +%s); \
	  (cd $(NOTORCH_DIR) && ctest -j $(JOBS) -L '^unit$$' --output-on-failure) && \
	  (cd $(BUILD_DIR) && ctest -j $(JOBS) -L '^unit_torch$$' --output-on-failure); \
	  rc=$$?; echo "test-fast: $$(( $$(date +%s) - start )) s" >&2; exit $$rc

# Every C++ file of the tree against .clang-format (clang-format 14); `make format` rewrites them.
format-check: setup
	@bash scripts/format.sh check

format: setup
	@bash scripts/format.sh fix

# The calibformer command alone (no test executables): what a user needs, and what the demo runs.
calibformer: configure
	$(call timed_build,$(BUILD_DIR),build (calibformer only),--target calibformer)

demo: calibformer
	@bash scripts/demo.sh $(BIN)
	@bash scripts/demo_real_overlay.sh $(BIN) $(SHARED_DIR)
	@bash scripts/demo_calibrate.sh $(BIN) $(SHARED_DIR)

# ASan + UBSan (docs/reliability.md): every unit and integration test, or the parser tests only.
sanitize: setup
	@SHARED_DIR=$(SHARED_DIR) JOBS=$(JOBS) bash scripts/sanitize.sh all

sanitize-parsers: setup
	@SHARED_DIR=$(SHARED_DIR) JOBS=$(JOBS) bash scripts/sanitize.sh parsers

bench: setup
	@$(MAKE) --no-print-directory build CMAKE_ARGS="$(CMAKE_ARGS) -DCALIBFORMER_BUILD_BENCHMARKS=ON"
	@bash scripts/run_benchmarks.sh $(BUILD_DIR)

# Fuzzing: clang-14 + libFuzzer build in build-fuzz, each target FUZZ_SECONDS.
fuzz: setup
	@FUZZ_SECONDS=$(FUZZ_SECONDS) SHARED_DIR=$(SHARED_DIR) JOBS=$(JOBS) bash scripts/fuzz.sh

clean:
	rm -rf $(BUILD_DIR)
