# Cairn's entry points. A newcomer needs two:
#   make run    set up, build, and run Cairn's main job on the built-in stones
#   make test   set up, build, and run the whole test suite
BUILD ?= build
JOBS ?= $(shell nproc)
CMAKE_FLAGS ?=
# Let ccache hit across clones in other folders (CI builds a fresh clone).
export CCACHE_BASEDIR := $(CURDIR)
export CCACHE_NOHASHDIR := true
# The release build and the fuzz build (`make fuzz`) together take about 6 GB
# of cache: at ccache's default 5 GB they evicted each other.
export CCACHE_MAXSIZE ?= 12G

.PHONY: setup configure build run test bench clean format fuzz sanitize

setup:
	@.ci/setup

$(BUILD)/build.ninja:
	cmake -S . -B $(BUILD) -G Ninja $(CMAKE_FLAGS)

configure: setup $(BUILD)/build.ninja

build: configure
	cmake --build $(BUILD) -j $(JOBS)

run: build
	$(BUILD)/bin/cairn plan --library assets/stones/default --count 4 -o $(BUILD)/plan.json

test: build
	ctest --test-dir $(BUILD) --output-on-failure -j $(JOBS)

# Every fuzz target (tests/fuzz) for FUZZ_SECONDS each (or N executions:
# FUZZ_SECONDS=2000x), from its seeds, with
# ASan + UBSan, in its own clang build folder; prints the table of
# docs/reliability.md and fails on any crash, hang or leak.
FUZZ_BUILD ?= build-fuzz
FUZZ_SECONDS ?= 60
FUZZ_TARGETS ?=
export FUZZ_SEED ?= 1
$(FUZZ_BUILD)/build.ninja:
	CC=clang CXX=clang++ cmake -S . -B $(FUZZ_BUILD) -G Ninja -DCAIRN_FUZZ=ON $(CMAKE_FLAGS)

fuzz: setup $(FUZZ_BUILD)/build.ninja
	cmake --build $(FUZZ_BUILD) -j $(JOBS) --target cairn_fuzz_all
	tests/fuzz/run_fuzz $(FUZZ_BUILD) $(FUZZ_SECONDS) $(FUZZ_TARGETS)

# The test suite with ASan + UBSan (undefined behaviour aborts), built in the
# fuzz build folder, whose libraries are already instrumented, with the fuzz
# targets' documented third-party leak suppressions. tests/sanitize_skip.txt
# names the long runs it leaves out, and why; SANITIZE_LABELS (a ctest -L
# regex) runs only those labels, as CI does (docs/reliability.md).
SANITIZE_SKIP := ^($(shell grep -v '^\#' tests/sanitize_skip.txt | grep . | paste -sd'|'))$$
SANITIZE_LABELS ?=
sanitize: setup $(FUZZ_BUILD)/build.ninja
	cmake --build $(FUZZ_BUILD) -j $(JOBS)
	LSAN_OPTIONS=suppressions=$(CURDIR)/tests/fuzz/lsan.supp:print_suppressions=0 \
	UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
	  ctest --test-dir $(FUZZ_BUILD) --output-on-failure -j $(JOBS) -E '$(SANITIZE_SKIP)' \
	  $(if $(SANITIZE_LABELS),-L '$(SANITIZE_LABELS)')

clean:
	rm -rf $(BUILD)

format:
	git ls-files '*.cc' '*.h' | xargs clang-format -i
