# Set-up and everyday jobs. Every target bootstraps the local virtual environment (.venv)
# from the package index on first use and is idempotent.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed-stamp
OUT    ?= results

.PHONY: all reproduce test test-python bench lint format clean venv

all: test

venv: $(STAMP)

$(STAMP): pyproject.toml
	@test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test]'
	@touch $@

reproduce: $(STAMP)
	$(BIN)/twr reproduce --out $(OUT)

test: test-python

test-python: $(STAMP)
	$(BIN)/python -m pytest

bench: $(STAMP)
	$(BIN)/twr bench all --out docs/benchmarks.md

lint: $(STAMP)
	$(BIN)/ruff check src tests tools
	$(BIN)/ruff format --check src tests tools

format: $(STAMP)
	$(BIN)/ruff format src tests tools
	$(BIN)/ruff check --fix src tests tools

clean:
	rm -rf build dist src/*.egg-info .pytest_cache .ruff_cache
