# Two entry points on a fresh Debian 12 machine:
#   make test   install missing packages, configure, build, run every test (non-zero on failure)
#   make demo   the main job on the embedded default objects
BUILD_DIR ?= build
JOBS ?= $(shell nproc)
DEMO_OUT ?= demo_out

.PHONY: all deps configure build test demo bench clean

all: build

deps:
	bash scripts/install-deps.sh

configure: deps
	cmake -S . -B $(BUILD_DIR) -DCMAKE_BUILD_TYPE=Release

build: configure
	cmake --build $(BUILD_DIR) -j $(JOBS)

test: build
	cd $(BUILD_DIR) && ctest --output-on-failure -j $(JOBS)

# The demo needs only the command-line binary, not the tests and benchmarks.
demo: configure
	cmake --build $(BUILD_DIR) -j $(JOBS) --target cascade
	$(BUILD_DIR)/bin/cascade demo --out $(DEMO_OUT)

clean:
	rm -rf $(BUILD_DIR) $(DEMO_OUT)
