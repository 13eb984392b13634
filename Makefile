# millac — one Makefile for setup, tests, the demo pipeline and benchmarks.
#   make demo    set up .venv and run the paper's mill end to end (out/)
#   make test    the test suite CI runs (skips tests marked slow)
#   make bench   speed-against-error benchmarks (docs/benchmarks.md)
PY      ?= python3
VENV    := .venv
BIN     := $(VENV)/bin
STAMP   := $(VENV)/.installed
MILLAC  := $(BIN)/millac
OUT     := out
CONFIG  := configs/hosseini2011.yaml

.PHONY: all install demo test test-all lint format bench clean distclean
all: demo

$(STAMP): pyproject.toml
	$(PY) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -e '.[dev]'
	touch $@

install: $(STAMP)

$(OUT):
	mkdir -p $(OUT)

# ------------------------------------------------------------------ the pipeline
$(OUT)/sim.h5: $(CONFIG) $(STAMP) | $(OUT)
	$(MILLAC) simulate $(CONFIG) -o $@ --force

demo: $(OUT)/sim.h5

# ------------------------------------------------------------------ checks
test: $(STAMP)
	$(BIN)/python -m pytest -q -m "not slow"

test-all: $(STAMP)
	$(BIN)/python -m pytest -q

lint: $(STAMP)
	$(BIN)/ruff check millacoustic tests benchmarks
	$(BIN)/ruff format --check millacoustic tests benchmarks

format: $(STAMP)
	$(BIN)/ruff format millacoustic tests benchmarks
	$(BIN)/ruff check --fix millacoustic tests benchmarks

bench: $(STAMP)
	$(BIN)/python -m benchmarks.run_all

clean:
	rm -rf $(OUT)

distclean: clean
	rm -rf $(VENV) *.egg-info .pytest_cache .ruff_cache
	find . -name __pycache__ -type d -prune -exec rm -rf {} +
