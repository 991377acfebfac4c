# Set-up and everyday jobs. Every target bootstraps the local virtual environment (.venv)
# from the package index on first use (the C extension is built by that install) and is
# idempotent.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed-stamp
OUT    ?= results
EXTRAS := test,web,mujoco
# Every package the install resolves, pinned to the versions the tests were run with (the
# build's setuptools, wheel and cffi too: pip hands PIP_CONSTRAINT to the isolated build).
# `make lock` refreshes it from the package index's current versions.
LOCK   := requirements.lock
PIN    := PIP_CONSTRAINT=$(abspath $(LOCK))
# Everything the editable install compiles or packages: a change re-installs.
INSTALL_DEPS := pyproject.toml $(LOCK) $(wildcard setup.py) $(wildcard csrc/sources.mk csrc/src/*.[ch] csrc/include/twr/*.h)

# numpy 2.4 switches its SIMD loops off by group (X86_V3 holds AVX2 and FMA3, X86_V4 AVX-512)
# and ignores a request in the older names with an ImportWarning: an environment written for
# older numpy (AVX2 FMA3 AVX512F ...) is mapped onto the groups, so the loops do go off.
ifneq ($(filter AVX2 FMA3 AVX512F,$(NPY_DISABLE_CPU_FEATURES)),)
export NPY_DISABLE_CPU_FEATURES := X86_V3 X86_V4 AVX512_ICL AVX512_SPR
endif
# As on another processor: OpenBLAS's Sandybridge kernels and numpy without its AVX2 and
# AVX-512 loops move the last digits of every LAPACK and BLAS result (see tests/tolerances.py).
OTHER_CPU := OPENBLAS_CORETYPE=Sandybridge NPY_DISABLE_CPU_FEATURES="X86_V3 X86_V4 AVX512_ICL AVX512_SPR"

.PHONY: all reproduce test test-other-cpu test-rounding test-python test-c test-web bench lint format web \
	clean venv lock lock-check

all: test

venv: $(STAMP)

$(STAMP): $(INSTALL_DEPS)
	@test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(PIN) $(BIN)/python -m pip install --quiet --upgrade pip setuptools wheel
	$(PIN) $(BIN)/python -m pip install --quiet -e '.[$(EXTRAS)]'
	@touch $@

# A fresh environment from the index's newest versions, frozen into the lock. Run it, then
# `make test`, and commit the lock with what it changed.
lock:
	rm -rf .venv-lock
	$(PYTHON) -m venv .venv-lock
	.venv-lock/bin/python -m pip install --quiet --upgrade pip setuptools wheel
	.venv-lock/bin/python -m pip install --quiet -e '.[$(EXTRAS)]'
	{ echo "# The versions make test and make reproduce install (make lock refreshes them)."; \
	  .venv-lock/bin/python -m pip freeze --all --exclude-editable; } > $(LOCK)
	rm -rf .venv-lock
	@echo "wrote $(LOCK): $$(grep -vc '^#' $(LOCK)) packages"

# The lock is current: what the install resolved under it is exactly the lock, nothing
# missing (a dependency added to pyproject.toml but not locked) and nothing stale.
lock-check: $(STAMP)
	@$(BIN)/python -m pip freeze --all --exclude-editable | sort > $(VENV)/.frozen
	@grep -v '^#' $(LOCK) | sort | diff -u - $(VENV)/.frozen \
	  || { echo "lock-check: $(LOCK) is not what the install resolves: run make lock"; exit 1; }
	@echo "lock-check: $(LOCK) is current ($$(grep -vc '^#' $(LOCK)) packages)"

reproduce: $(STAMP)
	$(BIN)/twr reproduce --out $(OUT)

# Every test: Python (which also checks C against Python on the vectors), the C library's
# own tests under the sanitizers, and the page. Each runner runs even when one before it
# failed; the last lines say how each ended.
test: $(STAMP)
	@failed=0; summary=""; \
	for runner in test-python test-c test-web; do \
	  if $(MAKE) --no-print-directory $$runner; then summary="$$summary\n  $$runner: passed"; \
	  else summary="$$summary\n  $$runner: FAILED"; failed=1; fi; \
	done; \
	printf "make test:$$summary\n"; exit $$failed

# The whole suite as on another processor (what ../shared/tools/as-new-machine --other-cpu
# does here, for a contributor who has no such tool).
test-other-cpu: $(STAMP)
	$(OTHER_CPU) $(MAKE) --no-print-directory test

# What of the suite depends on the processor's BLAS and numpy kernels, with the other kernels:
# pytest and the page's regeneration check. libtwr's own tests and the page's unit tests
# compute in C and JavaScript on the committed vectors, which no BLAS kernel touches.
test-rounding: $(STAMP)
	@failed=0; summary=""; \
	if $(OTHER_CPU) $(MAKE) --no-print-directory test-python; then summary="$$summary\n  test-python (other kernels): passed"; \
	else summary="$$summary\n  test-python (other kernels): FAILED"; failed=1; fi; \
	if $(OTHER_CPU) $(MAKE) --no-print-directory -C web check-vectors PYTHON=$(abspath $(BIN)/python); then \
	  summary="$$summary\n  web check-vectors (other kernels): passed"; \
	else summary="$$summary\n  web check-vectors (other kernels): FAILED"; failed=1; fi; \
	printf "make test-rounding:$$summary\n"; exit $$failed

# pytest on every core (pytest-xdist), a test file per worker at a time: a file's fixtures are
# built once. PYTEST_JOBS=0 runs it in pytest's own process.
PYTEST_JOBS ?= $(shell nproc 2>/dev/null || echo 1)

test-python: $(STAMP)
	$(BIN)/python -m pytest -n $(PYTEST_JOBS) --dist loadfile

test-c: $(STAMP)
	@if [ -f csrc/Makefile ]; then $(MAKE) -C csrc test PYTHON=$(abspath $(BIN)/python); fi

test-web: $(STAMP)
	@if [ -f web/Makefile ]; then $(MAKE) -C web test PYTHON=$(abspath $(BIN)/python); fi

web: $(STAMP)
	@if [ -f web/Makefile ]; then $(MAKE) -C web build PYTHON=$(abspath $(BIN)/python); fi

bench: $(STAMP)
	$(BIN)/twr bench all --out docs/benchmarks.md

lint: $(STAMP)
	$(BIN)/ruff check src tests tools
	$(BIN)/ruff format --check src tests tools

format: $(STAMP)
	$(BIN)/ruff format src tests tools
	$(BIN)/ruff check --fix src tests tools

clean:
	rm -rf build dist src/*.egg-info .pytest_cache .ruff_cache .venv-lock
