# Quick start: `make demo` runs the main job, `make test` runs every test. Both install what
# they need first (Debian packages via apt, Python packages into $(VENV)).
VENV ?= .venv
PYTHON := $(VENV)/bin/python
JOBS ?= 2
BUILD := build
CMAKE ?= cmake

.PHONY: all setup install demo test test-cpp test-python cross-test cpp inplace format lint clean

all: install

setup:
	./scripts/setup

# The package, built by scikit-build-core into the venv, with its simulation and test extras.
install: setup
	$(PYTHON) -m pip install -q --disable-pip-version-check --no-build-isolation \
	  -Cbuild-dir=$(BUILD)/wheel '.[sim,test,dev]'

demo: install
	$(VENV)/bin/hexguide demo --out out/demo

# The C++ core alone, as on the robot, with its GoogleTest suite and warnings as errors.
cpp: setup
	$(CMAKE) -S cpp -B $(BUILD)/cpp -DCMAKE_BUILD_TYPE=Release -DHEXGUIDE_BUILD_TESTS=ON -DHEXGUIDE_WERROR=ON
	$(CMAKE) --build $(BUILD)/cpp -j $(JOBS)

test-cpp: cpp
	cd $(BUILD)/cpp && ctest --output-on-failure -j $(JOBS)

test-python: install
	$(PYTHON) -m pytest -q

# The robot's build under emulation: the core, its tests, the extension and a wheel for aarch64,
# the C++ tests (long property tests in their short mode) and the Python smoke suite under
# qemu-aarch64 against this machine's results (docs/deployment.md).
cross-test: install
	PYTHON=$(PYTHON) ./scripts/deploy --short

test: test-cpp test-python cross-test

# Development loop: the extension written into python/hexguide, used with PYTHONPATH=python.
inplace:
	$(CMAKE) -S . -B $(BUILD)/inplace -G Ninja -DCMAKE_BUILD_TYPE=Release -DHEXGUIDE_INPLACE=ON \
	  -Dpybind11_DIR=$$($(PYTHON) -m pybind11 --cmakedir) -DPython_EXECUTABLE=$(abspath $(PYTHON))
	$(CMAKE) --build $(BUILD)/inplace -j $(JOBS)

format:
	$(VENV)/bin/ruff format python tests/python
	find cpp bindings tests/cpp -name '*.[ch]pp' | xargs clang-format -i

lint:
	$(VENV)/bin/ruff check python tests/python
	$(VENV)/bin/ruff format --check python tests/python
	find cpp bindings tests/cpp -name '*.[ch]pp' | xargs clang-format --dry-run --Werror

clean:
	rm -rf $(BUILD) out

# Sanitizers (docs/reliability.md): the C++ core, its tests and the extension built with
# AddressSanitizer + UndefinedBehaviorSanitizer (LeakSanitizer on), both suites run with them;
# then ThreadSanitizer on the C++ suite and the threaded Python tests. SANITIZE_TESTS is the
# Python set run under ASan (the whole suite: SANITIZE_TESTS=tests/python). The reports go to
# $(SAN)/logs; any report fails the target. SANITIZE_PENDING_* leave out the findings not yet
# fixed (docs/reliability.md, "Sanitizers"); empty them once fixed.
SANITIZE_TESTS ?= tests/python/test_hardening.py tests/python/test_route.py \
  tests/python/test_force_rls.py tests/python/test_clustering.py tests/python/test_ellipse.py \
  tests/python/test_elevation.py tests/python/test_point_cloud.py tests/python/test_sobel.py \
  tests/python/test_tracking.py tests/python/test_fuzz.py tests/python/test_threads.py
TSAN_TESTS ?= tests/python/test_threads.py tests/python/test_hardening.py
SANITIZE_PENDING_CTEST ?=
SANITIZE_PENDING_PYTEST ?= -k "not voxel"
SAN := $(BUILD)/sanitize
SAN_LOGS := $(abspath $(SAN))/logs
# The interpreter does not link libstdc++: preloaded after the runtime, so that the runtime's
# interceptor of C++ exceptions finds the real __cxa_throw.
ASAN_LIB = $$($(CXX) -print-file-name=libasan.so) $$($(CXX) -print-file-name=libstdc++.so)
TSAN_LIB = $$($(CXX) -print-file-name=libtsan.so) $$($(CXX) -print-file-name=libstdc++.so)
# Reports to files: pytest captures the standard error of a dying process.
ASAN_ENV = ASAN_OPTIONS=detect_leaks=1:log_path=$(SAN_LOGS)/asan \
  LSAN_OPTIONS=suppressions=$(CURDIR)/scripts/sanitize/lsan.supp:print_suppressions=0 \
  UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1:log_path=$(SAN_LOGS)/ubsan
TSAN_ENV = TSAN_OPTIONS=second_deadlock_stack=1:log_path=$(SAN_LOGS)/tsan:suppressions=$(CURDIR)/scripts/sanitize/tsan.supp
# Fails, printing them, when a run left reports.
SAN_CHECK = if ls $(SAN_LOGS)/* >/dev/null 2>&1; then cat $(SAN_LOGS)/*; exit 1; fi

.PHONY: sanitize sanitize-asan sanitize-tsan fuzz-long fuzz-atheris soak

sanitize: sanitize-asan sanitize-tsan

# $(1): asan or tsan; $(2): the CMake HEXGUIDE_SANITIZE value.
define san_builds
	$(CMAKE) -S cpp -B $(SAN)/$(1)-cpp -DCMAKE_BUILD_TYPE=RelWithDebInfo -DHEXGUIDE_BUILD_TESTS=ON \
	  -DHEXGUIDE_SANITIZE=$(2)
	$(CMAKE) --build $(SAN)/$(1)-cpp -j $(JOBS)
	rm -rf $(SAN)/$(1)-py/python && mkdir -p $(SAN)/$(1)-py/python
	cp -r python/hexguide $(SAN)/$(1)-py/python/ && rm -f $(SAN)/$(1)-py/python/hexguide/_core*.so
	ln -sfn $(CURDIR)/scenarios $(SAN)/$(1)-py/scenarios
	$(CMAKE) -S . -B $(SAN)/$(1)-ext -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
	  -DHEXGUIDE_SANITIZE=$(2) -DHEXGUIDE_MODULE_DIR=$(abspath $(SAN))/$(1)-py/python/hexguide \
	  -Dpybind11_DIR=$$($(PYTHON) -m pybind11 --cmakedir) -DPython_EXECUTABLE=$(abspath $(PYTHON))
	$(CMAKE) --build $(SAN)/$(1)-ext -j $(JOBS)
endef

sanitize-asan: setup
	$(call san_builds,asan,address)
	rm -rf $(SAN_LOGS) && mkdir -p $(SAN_LOGS)
	cd $(SAN)/asan-cpp && $(ASAN_ENV) ctest --output-on-failure -j $(JOBS) $(if $(SANITIZE_PENDING_CTEST),-E '$(SANITIZE_PENDING_CTEST)')
	@$(SAN_CHECK)
	LD_PRELOAD="$(ASAN_LIB)" $(ASAN_ENV) PYTHONPATH=$(SAN)/asan-py/python \
	  $(PYTHON) -m pytest -q -p no:cacheprovider $(SANITIZE_TESTS) $(SANITIZE_PENDING_PYTEST)
	@$(SAN_CHECK)

sanitize-tsan: setup
	$(call san_builds,tsan,thread)
	rm -rf $(SAN_LOGS) && mkdir -p $(SAN_LOGS)
	cd $(SAN)/tsan-cpp && $(TSAN_ENV) ctest --output-on-failure -j $(JOBS)
	@$(SAN_CHECK)
	LD_PRELOAD="$(TSAN_LIB)" $(TSAN_ENV) PYTHONPATH=$(SAN)/tsan-py/python \
	  $(PYTHON) -m pytest -q -p no:cacheprovider $(TSAN_TESTS)
	@$(SAN_CHECK)

# The long fuzz run (20x the suite's examples per test) and the coverage-guided fuzzer.
fuzz-long: install
	HEXGUIDE_FUZZ_PROFILE=long $(PYTHON) -m pytest -q -p no:cacheprovider \
	  tests/python/test_fuzz.py --hypothesis-show-statistics
fuzz-atheris: install
	$(PYTHON) -m pip install -q --disable-pip-version-check 'atheris>=2.3'
	$(PYTHON) tests/fuzz/fuzz_entry_points.py -atheris_runs=$${RUNS:-20000}

# The simulated hour through GuideController (docs/reliability.md).
soak: install
	$(PYTHON) tests/python/test_soak.py --seconds 3600 --window 600
