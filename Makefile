# Two entry points: `make demo` runs the embedded default scenario, `make test` runs lint and tests.
# Each creates the virtualenv (.venv) on first use and installs only what it needs: `demo` the
# package alone, `test` the dev, notebooks, dask and video extras, `docs` the docs extra.
PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
# --no-compile: byte-compiling every installed package costs more than half of the install;
# Python compiles the modules a run imports on first use, and keeps them. Not where the
# environment sets PYTHONDONTWRITEBYTECODE: every process would compile numpy, scipy, pandas
# and the rest from source again (in such a venv a 10-robot `asyncmsn run` took 5.5 s, the bare
# import of numpy, scipy, pandas and simpy 2.8 s). The targets below run without it, so the
# first run writes the bytecode that later ones, in or out of make, read.
unexport PYTHONDONTWRITEBYTECODE
PIP := $(BIN)/python -m pip install -q --disable-pip-version-check --no-compile

.PHONY: demo gif test test-all lint bench docs validate clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)

# One stamp per set of extras, each remade when pyproject.toml changes.
$(VENV)/.installed-run: pyproject.toml | $(BIN)/python
	$(PIP) -e .
	touch $@

$(VENV)/.installed-dev: pyproject.toml | $(BIN)/python
	$(PIP) -e '.[dev,notebooks,dask,video]'
	touch $@

$(VENV)/.installed-ns3: pyproject.toml | $(BIN)/python
	$(PIP) -e '.[ns3]'
	touch $@

$(VENV)/.installed-docs: pyproject.toml | $(BIN)/python
	$(PIP) -e '.[docs]'
	touch $@

demo: $(VENV)/.installed-run
	$(BIN)/asyncmsn run --out results/demo

# The README's animation of the default scenario (runs it first if results/demo is unfinished).
gif: $(VENV)/.installed-run
	test -f results/demo/summary.json || $(BIN)/asyncmsn run --out results/demo
	$(BIN)/asyncmsn animate results/demo --out docs/default_scenario.gif --every 4 --dpi 60

lint: $(VENV)/.installed-dev
	$(BIN)/ruff check asyncmsn tests benchmarks analysis validation
	$(BIN)/ruff format --check asyncmsn tests benchmarks analysis validation

test: lint
	$(BIN)/python -m pytest -q -n 2 -m "not slow"

test-all: lint
	$(BIN)/python -m pytest -q -n 2

bench: $(VENV)/.installed-run
	$(BIN)/python benchmarks/throughput.py

# The site in site/ (broken links and anchors fail the build); `$(BIN)/mkdocs serve` previews it.
docs: $(VENV)/.installed-docs
	NO_MKDOCS_2_WARNING=1 $(BIN)/mkdocs build --strict

# asyncmsn's SINR reception against ns-3.44 LR-WPAN (the ns3 extra, 69 MB; about 15 min),
# after the ns-3 tests (the backend, radio.backend: ns3), one process for one ns-3 import.
validate: $(VENV)/.installed-ns3
	$(BIN)/python -m pytest -q -m ns3 -p no:xdist
	$(BIN)/python validation/ns3/validate.py

clean:
	rm -rf $(VENV) results site .pytest_cache .hypothesis
