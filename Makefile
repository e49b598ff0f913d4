# Entry points of the reproduction. `make reproduce` and `make test` are all a newcomer needs.
SHELL := /bin/bash
PYTHON ?= python3.11
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
CORES ?= all
SNAKEMAKE := $(PY) -m snakemake --cores $(CORES)

.PHONY: reproduce test lint lock clean env fig06 fig09 fig10 fig11 fig12 fig13 timing bench help

help:
	@echo "make reproduce   build .venv from environment.lock and run the whole pipeline -> results/report/index.html"
	@echo "make test        unit tests, workflow tests, lint"
	@echo "make fig06 ...   rebuild one figure (fig06 fig09 fig10 fig11 fig12 fig13) and what it needs"
	@echo "make lock        regenerate environment.lock (hashes, Python 3.11.7) from pyproject.toml"
	@echo "make clean       remove results/, logs/ and Snakemake's state (keeps .venv)"

# The environment: created if missing, re-synced whenever the lock or pyproject.toml changes.
$(STAMP): environment.lock pyproject.toml
	@test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --disable-pip-version-check --require-hashes -r environment.lock
	$(PY) -m pip install --quiet --disable-pip-version-check --no-deps -e .
	$(PY) -m ipykernel install --sys-prefix --name isolator --display-name "isolator (.venv)" >/dev/null
	@touch $@

env: $(STAMP)

reproduce: $(STAMP)
	$(SNAKEMAKE)

test: $(STAMP)
	$(PY) -m pytest -q
	$(MAKE) --no-print-directory lint

lint: $(STAMP)
	$(PY) -m ruff check src tests workflow/scripts
	$(PY) -m snakemake --lint

fig06 fig09 fig10 fig11 fig12 fig13: $(STAMP)
	$(SNAKEMAKE) results/figures/$@.png

lock:
	$(PYTHON) -m venv .tools
	.tools/bin/python -m pip install --quiet --disable-pip-version-check uv
	.tools/bin/uv pip compile pyproject.toml --generate-hashes --python-version 3.11.7 \
	    --output-file environment.lock --no-header --quiet
	@echo "environment.lock regenerated; run make reproduce or make test to re-sync .venv"

clean:
	find results -mindepth 1 ! -name README.md -exec rm -rf {} +
	rm -rf logs .snakemake
