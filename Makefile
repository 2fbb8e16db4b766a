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

# The Python suite on $(JOBS) worker processes (pytest-xdist), here and under ASan; every test
# is independent of the others and of load.
PYTEST_WORKERS = -n $(JOBS)
test-python: install
	$(PYTHON) -m pytest -q $(PYTEST_WORKERS)

# The robot's build under emulation: the core, its tests, the extension and a wheel for aarch64,
# the C++ tests (long property tests in their short mode) and the Python smoke suite under
# qemu-aarch64 against this machine's results (docs/deployment.md).
cross-test: install
	PYTHON=$(PYTHON) ./scripts/deploy --short

# Every test: the C++ suite, the Python suite, the robot's build under emulation, and the
# sanitizers' lean stage (docs/reliability.md, "Sanitizers").
test: test-cpp test-python cross-test sanitize-ci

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
# then ThreadSanitizer on the C++ suite and the threaded Python tests. One build tree per
# sanitizer holds the core, the GoogleTest suite and the extension, so the core is compiled once
# for both. `make sanitize` is the full run: SANITIZE_TESTS is the Python set under ASan (the
# whole suite: SANITIZE_TESTS=tests/python), TSAN_TESTS the one under TSan. `make sanitize-ci`
# is the lean stage of `make test`: the C++ suite in its short mode and SANITIZE_CI_TESTS under
# ASan, only the threaded tests under TSan, the TSan build limited to what they need. The
# reports go to $(SAN)/logs; any report fails the target.
SANITIZE_CI_TESTS ?= tests/python/test_hardening.py tests/python/test_route.py \
  tests/python/test_force_rls.py tests/python/test_clustering.py tests/python/test_ellipse.py \
  tests/python/test_elevation.py tests/python/test_point_cloud.py tests/python/test_sobel.py \
  tests/python/test_tracking.py tests/python/test_fuzz.py tests/python/test_threads.py \
  tests/python/test_perception.py tests/python/test_mpc.py tests/python/test_cbf.py \
  tests/python/test_mpc_trailer.py tests/python/test_mpc_exact.py
SANITIZE_TESTS ?= $(SANITIZE_CI_TESTS) tests/python/test_perception_scenes.py \
  tests/python/test_tracking_scenarios.py tests/python/test_mpc_conflict.py \
  tests/python/test_force_compliance.py tests/python/test_force_estimation.py \
  tests/python/test_validation.py tests/python/test_config.py
TSAN_TESTS ?= tests/python/test_threads.py tests/python/test_hardening.py \
  tests/python/test_perception.py tests/python/test_clustering.py \
  tests/python/test_mpc_determinism.py
# The threaded Python tests: objects shared between threads, and the perception thread beside
# the planner.
TSAN_CI_TESTS ?= tests/python/test_threads.py tests/python/test_hardening.py \
  tests/python/test_perception.py tests/python/test_clustering.py -k "thread or concurrent"
SAN := $(BUILD)/sanitize
SAN_LOGS := $(abspath $(SAN))/logs
# Enough optimisation for the suites to run in time, line tables for the reports' stacks.
SAN_CXX_FLAGS ?= -O1 -g1 -DNDEBUG
# Paths below the checkout made relative, so that another clone of the same sources (CI's)
# reuses this machine's objects, as the cross build does.
SAN_CCACHE = CCACHE_BASEDIR=$(CURDIR) CCACHE_NOHASHDIR=1
# The interpreter does not link libstdc++: preloaded after the runtime, so that the runtime's
# interceptor of C++ exceptions finds the real __cxa_throw. Between them, the wrapper of
# __cxa_demangle that lets a leak report name the owner of a demangled name
# (scripts/sanitize/demangle_frame.c).
DEMANGLE_FRAME := $(SAN)/libdemangle_frame.so
ASAN_LIB = $$($(CXX) -print-file-name=libasan.so) $(abspath $(DEMANGLE_FRAME)) \
  $$($(CXX) -print-file-name=libstdc++.so)
TSAN_LIB = $$($(CXX) -print-file-name=libtsan.so) $$($(CXX) -print-file-name=libstdc++.so)
# Reports to files: pytest captures the standard error of a dying process. use_tls=0: GCC 12's
# LeakSanitizer crashes now and then while it scans the threads' dynamic TLS at exit
# (docs/reliability.md, "Sanitizers"); what only TLS holds is then suppressed by name.
ASAN_ENV = ASAN_OPTIONS=detect_leaks=1:log_path=$(SAN_LOGS)/asan \
  LSAN_OPTIONS=use_tls=0:suppressions=$(CURDIR)/scripts/sanitize/lsan.supp:print_suppressions=0 \
  UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1:log_path=$(SAN_LOGS)/ubsan
# OpenBLAS on one thread: numpy's bundled OpenBLAS hands work to its own worker threads and
# waits for them by polling flags, which ThreadSanitizer cannot see (it is not instrumented), so
# every threaded BLAS call would be reported as a race (docs/reliability.md, "Sanitizers").
TSAN_ENV = OPENBLAS_NUM_THREADS=1 \
  TSAN_OPTIONS=second_deadlock_stack=1:log_path=$(SAN_LOGS)/tsan:suppressions=$(CURDIR)/scripts/sanitize/tsan.supp
# Prints the reports a run left and fails; else fails with the run's own status $$s (a failing
# test whose process left no report).
SAN_CHECK = if ls $(SAN_LOGS)/* >/dev/null 2>&1; then cat $(SAN_LOGS)/*; exit 1; fi; exit $$s

.PHONY: sanitize sanitize-asan sanitize-tsan sanitize-ci sanitize-ci-asan sanitize-ci-tsan
.PHONY: fuzz-long fuzz-atheris soak

sanitize: sanitize-asan sanitize-tsan
sanitize-ci: sanitize-ci-asan sanitize-ci-tsan

# $(1): asan or tsan; $(2): the CMake HEXGUIDE_SANITIZE value; $(3): the targets (empty: all).
# The instrumented module goes into a copy of the package, so the development module stays.
define san_build
	rm -rf $(SAN)/$(1)-py/python && mkdir -p $(SAN)/$(1)-py/python
	cp -r python/hexguide $(SAN)/$(1)-py/python/ && rm -f $(SAN)/$(1)-py/python/hexguide/_core*.so
	ln -sfn $(CURDIR)/scenarios $(SAN)/$(1)-py/scenarios
	$(CMAKE) -S . -B $(SAN)/$(1) -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
	  -DCMAKE_CXX_COMPILER_LAUNCHER=ccache \
	  -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="$(SAN_CXX_FLAGS)" -DHEXGUIDE_BUILD_TESTS=ON \
	  -DHEXGUIDE_SANITIZE=$(2) -DHEXGUIDE_MODULE_DIR=$(abspath $(SAN))/$(1)-py/python/hexguide \
	  -Dpybind11_DIR=$$($(PYTHON) -m pybind11 --cmakedir) -DPython_EXECUTABLE=$(abspath $(PYTHON))
	$(SAN_CCACHE) $(CMAKE) --build $(SAN)/$(1) -j $(JOBS) $(if $(3),--target $(3))
endef

# $(1): asan or tsan; $(2): the environment (with the runtime's options); $(3): the runtime to
# preload; $(4): the C++ run, from the build's cpp/; $(5): pytest's arguments.
define san_run
	rm -rf $(SAN_LOGS) && mkdir -p $(SAN_LOGS)
	cd $(SAN)/$(1)/cpp && $(2) $(4); s=$$?; $(SAN_CHECK)
	LD_PRELOAD="$(3)" $(2) PYTHONPATH=$(SAN)/$(1)-py/python \
	  $(PYTHON) -m pytest -q -p no:cacheprovider $(5); s=$$?; $(SAN_CHECK)
endef
SAN_CTEST = ctest --output-on-failure -j $(JOBS)

$(DEMANGLE_FRAME): scripts/sanitize/demangle_frame.c
	mkdir -p $(@D)
	$(CC) -shared -fPIC -O1 -fno-omit-frame-pointer -Wall -Wextra -o $@ $< -ldl

sanitize-asan: install $(DEMANGLE_FRAME)
	$(call san_build,asan,address)
	$(call san_run,asan,$(ASAN_ENV),$(ASAN_LIB),$(SAN_CTEST),$(PYTEST_WORKERS) $(SANITIZE_TESTS))

sanitize-tsan: install
	$(call san_build,tsan,thread)
	$(call san_run,tsan,$(TSAN_ENV),$(TSAN_LIB),$(SAN_CTEST),$(TSAN_TESTS))

# The long C++ property tests in their short mode (HEXGUIDE_TEST_SHORT), as cross-test runs them.
sanitize-ci-asan: install $(DEMANGLE_FRAME)
	$(call san_build,asan,address)
	$(call san_run,asan,HEXGUIDE_TEST_SHORT=1 $(ASAN_ENV),$(ASAN_LIB),$(SAN_CTEST),$(PYTEST_WORKERS) $(SANITIZE_CI_TESTS))

# Of the C++ suite only the files that start threads (hexguide_thread_tests), built and run.
sanitize-ci-tsan: install
	$(call san_build,tsan,thread,_core hexguide_thread_tests)
	$(call san_run,tsan,$(TSAN_ENV),$(TSAN_LIB),tests/hexguide_thread_tests,$(TSAN_CI_TESTS))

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
