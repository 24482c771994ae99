# Two commands do everything on a fresh machine:
#   make demo   create .venv, install gotpr, build the default city (Helsinki, offline)
#               with the quick evaluation; `make evaluate` runs the full one
#   make test   create .venv if needed, run the whole test suite
#   make test-fast  the unit and query tests only (pytest -m "not slow")
PYTHON ?= python3.11
VENV   ?= .venv
BIN    := $(VENV)/bin

.PHONY: setup demo evaluate test test-fast lint bench

$(BIN)/gotpr: pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -e '.[dev]'
	@touch $(BIN)/gotpr

setup: $(BIN)/gotpr

# demo and evaluate record their runs in the warehouse's own Dagster instance
# (warehouse/dagster_home, git-ignored), which docs/operations.md's `dagster dev` opens.
demo: setup
	HF_HUB_OFFLINE=1 $(BIN)/gotpr build helsinki

evaluate: setup
	HF_HUB_OFFLINE=1 $(BIN)/gotpr evaluate helsinki --full

test: setup
	HF_HUB_OFFLINE=1 $(BIN)/pytest -q

# The slow tests (a browser, a Dask cluster, dagster dev, full builds, training) are marked
# `slow` (pyproject.toml); everything else shares one session-built KITTI warehouse.
test-fast: setup
	HF_HUB_OFFLINE=1 $(BIN)/pytest -q -m "not slow"

lint: setup
	$(BIN)/ruff check .
	$(BIN)/python tools/check_layers.py

bench: setup
	$(BIN)/python bench/bench_build.py
