# millac — one Makefile for setup, tests, the demo pipeline and benchmarks.
#   make demo    set up .venv and run the paper's mill end to end (out/)
#   make test    the test suite CI runs (skips tests marked slow)
#   make bench   speed-against-error benchmarks (bench-out/benchmarks.md; the record is docs/benchmarks/,
#                indexed by docs/benchmarks.md: make bench-index)
PY      ?= python3
VENV    := .venv
BIN     := $(VENV)/bin
STAMP   := $(VENV)/.installed
MILLAC  := $(BIN)/millac
OUT     := out
CONFIG  := configs/hosseini2011.yaml

.PHONY: all install demo test test-all lint format bench bench-index clean distclean

# a stage that fails leaves no target behind that make would take for up to date
.DELETE_ON_ERROR:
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
# Each stage reruns only when its inputs changed. Wall times go to $(OUT)/timings.jsonl.
DATA    := data
RUN     := $(MILLAC) --timings $(OUT)/timings.jsonl

$(DATA)/hammer.h5: | $(STAMP)
	$(RUN) example-data $(DATA) --only hammer --force

$(DATA)/measured.h5: $(CONFIG) | $(STAMP) $(OUT)
	$(RUN) example-data $(DATA) --only measured --force

# The demo simulates the full 3D mill at the usual dt of 1e-4 s: the 2D slice's fewer,
# larger impacts give a period about 8x less precise (docs/benchmarks.md).
DEMO_SET ?= --set simulation.dimensions=3 --set simulation.dt_s=1e-4

$(OUT)/sim.h5: $(CONFIG) | $(STAMP) $(OUT)
	$(RUN) simulate $(CONFIG) -o $@ $(DEMO_SET) --force

$(OUT)/bank.h5: $(DATA)/hammer.h5 | $(STAMP) $(OUT)
	$(RUN) fit-tf $< -o $@ --plot $(OUT)/bank.png --force

$(OUT)/signal.h5: $(OUT)/sim.h5 $(OUT)/bank.h5
	$(RUN) synth $(OUT)/sim.h5 $(OUT)/bank.h5 -o $@ --pulse hertz --quasi-static remove \
	    --wav $(OUT)/signal.wav --force

$(OUT)/compare/compare.json: $(OUT)/signal.h5 $(DATA)/measured.h5
	$(RUN) compare $(OUT)/signal.h5 $(DATA)/measured.h5 -o $(OUT)/compare --force

$(OUT)/report.md: $(OUT)/compare/compare.json
	$(MILLAC) report $(OUT) --sim $(OUT)/sim.h5 --bank $(OUT)/bank.h5 \
	    --signal $(OUT)/signal.h5 --measured $(DATA)/measured.h5 \
	    --compare-dir $(OUT)/compare --timings $(OUT)/timings.jsonl --force
	@echo "report: $(OUT)/report.md"

# The inverse: a library of 25 short 3D states of the mill (filling x speed; 3D because the
# 2D slice's shoulder and power differ from the full mill's by 6 deg and 16 %), two seeds
# each (20-30 % less filling error than one on 20-60 s recordings, for twice the build:
# 15.5 minutes on 2 idle cores), heard through the demo's bank, then the demo's
# recording through infer (docs/infer.md). A rerun of the library skips its finished runs;
# the simulations are kept in $(OUT)/library/sims.
# The runs' settings (3D, dt 1e-4 s, 8 s after 3 s) are millac library's default profile;
# LIBRARY_SET adds --set overrides to them.
LIBRARY_SET ?=
$(OUT)/library/library.json: $(CONFIG) $(OUT)/bank.h5
	$(RUN) library $(CONFIG) -o $(OUT)/library --bank $(OUT)/bank.h5 \
	    --filling 0.2:0.4:5 --speed-fraction 0.6:0.8:5 --seeds 2 $(LIBRARY_SET) \
	    --sims $(OUT)/library/sims

$(OUT)/infer/state.json: $(DATA)/measured.h5 $(OUT)/bank.h5 $(OUT)/library/library.json
	$(RUN) infer $(DATA)/measured.h5 --bank $(OUT)/bank.h5 --mill $(CONFIG) -o $(OUT)/infer \
	    --library $(OUT)/library --force

series: | $(STAMP) $(OUT)
	$(MILLAC) series configs/series.yaml -o $(OUT)/series --force

.PHONY: data sim bank signal compare report series library infer
data: $(DATA)/hammer.h5 $(DATA)/measured.h5
sim: $(OUT)/sim.h5
bank: $(OUT)/bank.h5
signal: $(OUT)/signal.h5
compare: $(OUT)/compare/compare.json
report: $(OUT)/report.md
demo: $(OUT)/report.md
library: $(OUT)/library/library.json
infer: $(OUT)/infer/state.json

# ------------------------------------------------------------------ checks
test: $(STAMP)
	$(BIN)/python -m pytest -q -m "not slow" --durations=15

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

# the index page of the record docs/benchmarks/*.md (a test keeps it in step)
bench-index: $(STAMP)
	$(BIN)/python -m benchmarks.run_all --index docs/benchmarks.md

clean:
	rm -rf $(OUT) $(DATA)/*.h5

distclean: clean
	rm -rf $(VENV) *.egg-info .pytest_cache .ruff_cache
	find . -name __pycache__ -type d -prune -exec rm -rf {} +
