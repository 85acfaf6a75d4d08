# Two entry points: `make demo` runs the embedded default scenario, `make test` runs lint and tests.
# Each creates the virtualenv (.venv) on first use.
PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo gif test test-all lint bench validate clean

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -e '.[dev,notebooks,dask,video]'
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/asyncmsn run --out results/demo

# The README's animation of the default scenario (runs it first if results/demo is unfinished).
gif: $(STAMP)
	test -f results/demo/summary.json || $(BIN)/asyncmsn run --out results/demo
	$(BIN)/asyncmsn animate results/demo --out docs/default_scenario.gif --every 4 --dpi 60

lint: $(STAMP)
	$(BIN)/ruff check asyncmsn tests benchmarks analysis
	$(BIN)/ruff format --check asyncmsn tests benchmarks analysis

test: lint
	$(BIN)/python -m pytest -q -n 2 -m "not slow"

test-all: lint
	$(BIN)/python -m pytest -q -n 2

bench: $(STAMP)
	$(BIN)/python benchmarks/throughput.py

# asyncmsn's SINR reception against ns-3.44 LR-WPAN (installs the ns3 extra, 69 MB; ~15 min).
validate: $(STAMP)
	$(BIN)/python -m pip install -q -e '.[ns3]'
	$(BIN)/python validation/ns3/validate.py

clean:
	rm -rf $(VENV) results .pytest_cache .hypothesis
