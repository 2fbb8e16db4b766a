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
