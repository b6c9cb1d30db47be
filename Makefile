# Two entry points on a fresh Debian 12 machine:
#   make test   install missing packages, configure, build, run every test (non-zero on failure)
#   make demo   the main job on the embedded default objects
BUILD_DIR ?= build
JOBS ?= $(shell nproc)
DEMO_OUT ?= demo_out

SANITIZE_DIR ?= build-sanitize

.PHONY: all deps configure build test test-sanitize demo bench clean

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

# The demo needs only the command-line binary, not the tests and benchmarks.
demo: configure
	cmake --build $(BUILD_DIR) -j $(JOBS) --target cascade
	$(BUILD_DIR)/bin/cascade demo --out $(DEMO_OUT)

clean:
	rm -rf $(BUILD_DIR) $(SANITIZE_DIR) $(DEMO_OUT)
