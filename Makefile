# sensVLA developer entry points. Each target installs what it needs (through
# scripts/setup.sh), configures CMake with Ninja and builds.
#
#   make build        configure + build (RelWithDebInfo) into build/
#   make test         build, then run every ctest (unit, slow, interop; gpu skips without CUDA)
#   make test ASAN=1  AddressSanitizer/UBSan build in build-asan/, unit tests only
#   make bench        build, then run the benchmarks in bench/
#   make demo         build, then `sensvla demo --scale quick`: simulate, pretrain BEV, train the
#                     baseline and sensVLA, evaluate both, write runs/demo/report.md (DEMO_SCALE=full)
# LibTorch is the torch wheel's of the pinned Python environment (requirements.txt,
# created by scripts/setup.sh under ~/.cache/sensvla). To use another LibTorch:
#   make build PYTHON_ENV= CMAKE_ARGS=-DCMAKE_PREFIX_PATH=/path/to/torch/share/cmake

ASAN ?= 0
ifeq ($(ASAN),1)
BUILD ?= build-asan
CMAKE_ARGS += -DSENSVLA_ASAN=ON -DSENSVLA_BUILD_FUZZ=OFF -DSENSVLA_BUILD_BENCH=OFF
CTEST_ARGS ?= -L unit
# UB must fail a test, not just print.
export UBSAN_OPTIONS ?= halt_on_error=1:print_stacktrace=1
else
BUILD ?= build
CTEST_ARGS ?=
endif
JOBS ?= $(shell nproc)
PYTHON_ENV ?= $(shell bash scripts/venv-path.sh)
ifneq ($(PYTHON_ENV),)
CMAKE_ARGS += -DSENSVLA_PYTHON=$(PYTHON_ENV)/bin/python
endif

DEMO_SCALE ?= quick
DEMO_OUT ?= runs/demo

.PHONY: all setup configure build test bench demo clean

all: build

setup:
	@bash scripts/setup.sh

$(BUILD)/build.ninja: CMakeLists.txt requirements.txt
	cmake -S . -B $(BUILD) -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo $(CMAKE_ARGS)

configure: setup
	@$(MAKE) --no-print-directory $(BUILD)/build.ninja

build: configure
	cmake --build $(BUILD) -j $(JOBS)

# ctest runs $(JOBS) tests at once; one OpenMP thread each keeps LibTorch's
# workers from waiting on each other on cores the other tests hold
# (docs/benchmarks.md, Policy). A test that wants threads sets them itself.
test: build
	cd $(BUILD) && OMP_NUM_THREADS=$${OMP_NUM_THREADS:-1} ctest --output-on-failure -j $(JOBS) $(CTEST_ARGS)

bench: build
	bash scripts/bench.sh $(BUILD)

demo: build
	$(BUILD)/apps/sensvla/sensvla demo --scale $(DEMO_SCALE) --out $(DEMO_OUT)

clean:
	rm -rf build build-asan
