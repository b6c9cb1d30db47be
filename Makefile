# Two entry points on a fresh Debian 12 machine:
#   make test   install missing packages, configure, build, run every test (non-zero on failure)
#   make demo   the main job on the embedded default objects
BUILD_DIR ?= build
JOBS ?= $(shell nproc)
DEMO_OUT ?= demo_out

SANITIZE_DIR ?= build-sanitize
FUZZ_DIR ?= build-fuzz
FUZZ_SECONDS ?= 60
FUZZ_RUNS ?=
FUZZ_PARALLEL ?= 1

.PHONY: all deps configure build test test-sanitize fuzz demo bench clean

all: build

deps:
	bash scripts/install-deps.sh

configure: deps
	cmake -S . -B $(BUILD_DIR) -DCMAKE_BUILD_TYPE=Release

build: configure
	cmake --build $(BUILD_DIR) -j $(JOBS)

test: build
	cd $(BUILD_DIR) && ctest --output-on-failure -j $(JOBS)

# The whole suite under AddressSanitizer and UndefinedBehaviorSanitizer, in a build folder of its
# own (findings in dependencies are listed, with the reason, in tests/sanitize/*.supp).
test-sanitize: deps
	cmake -S . -B $(SANITIZE_DIR) -DCMAKE_BUILD_TYPE=Release -DCASCADE_SANITIZE=ON
	cmake --build $(SANITIZE_DIR) -j $(JOBS)
	cd $(SANITIZE_DIR) && \
	  ASAN_OPTIONS=detect_leaks=1:abort_on_error=1:strict_string_checks=1 \
	  LSAN_OPTIONS=suppressions=$(CURDIR)/tests/sanitize/lsan.supp:print_suppressions=0 \
	  UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
	  ctest --output-on-failure -j $(JOBS)

# The readers' libFuzzer targets (fuzz/) under ASan and UBSan, built with clang in a folder of
# their own, each run for FUZZ_SECONDS (or FUZZ_RUNS executions), FUZZ_PARALLEL at a time;
# non-zero when one of them finds something.
fuzz:
	bash scripts/install-deps.sh --fuzz
	cmake -S . -B $(FUZZ_DIR) -DCMAKE_BUILD_TYPE=Release -DCMAKE_CXX_COMPILER=clang++ \
	  -DCASCADE_FUZZ=ON -DCASCADE_BUILD_TESTS=OFF -DCASCADE_BUILD_BENCH=OFF
	cmake --build $(FUZZ_DIR) -j $(JOBS) --target fuzz_all
	FUZZ_RUNS=$(FUZZ_RUNS) FUZZ_PARALLEL=$(FUZZ_PARALLEL) bash fuzz/run.sh $(FUZZ_DIR) $(FUZZ_SECONDS)

# The demo needs only the command-line binary, not the tests and benchmarks.
demo: configure
	cmake --build $(BUILD_DIR) -j $(JOBS) --target cascade
	$(BUILD_DIR)/bin/cascade demo --out $(DEMO_OUT)

clean:
	rm -rf $(BUILD_DIR) $(SANITIZE_DIR) $(FUZZ_DIR) $(DEMO_OUT)
