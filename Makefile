# Entry points of the reproduction. `make reproduce` and `make test` are all a newcomer needs.
SHELL := /bin/bash
PYTHON ?= python3.11
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
CORES ?= all
SNAKEMAKE := $(PY) -m snakemake --workflow-profile workflow/profiles/default --cores $(CORES)
# hard limit of `make test-cluster`, seconds (bring-up, two workflow runs, checks, teardown)
CLUSTER_TIMEOUT ?= 1200

.PHONY: reproduce test test-cluster cluster lint fuzz lock clean clean-numba env fig06 fig09 fig10 fig11 fig12 fig13 timing design bench help chromium report report-pdf snakemake-report

help:
	@echo "make reproduce   build .venv from environment.lock and run the whole pipeline -> results/report/index.html"
	@echo "make test        unit tests, workflow tests, lint"
	@echo "make test-cluster  (root, Debian) the quick workflow on a real local Slurm cluster vs a local run"
	@echo "make cluster     run the whole pipeline on a Slurm cluster (workflow/profiles/slurm; see README)"
	@echo "make fig06 ...   rebuild one figure (fig06 fig09 fig10 fig11 fig12 fig13 timing design) and what it needs"
	@echo "make report      rebuild results/report/index.html; make snakemake-report: Snakemake's own report"
	@echo "make report-pdf  print the report to results/report/report.pdf (A4, headless Chromium; page counts in report_pages.json)"
	@echo "make fuzz        >= 10 000 hypothesis examples of forward kinematics (make test runs a few)"
	@echo "make lock        regenerate environment.lock (hashes, Python 3.11.7) from pyproject.toml"
	@echo "make bench       run every bench/*.py -> results/bench/*.json (timings of this machine)"
	@echo "make clean       remove results/, logs/ and Snakemake's state (keeps .venv)"
	@echo "make clean-numba remove numba's on-disk cache (after editing compiled code)"

# The environment: created if missing, re-synced whenever the lock or pyproject.toml changes.
$(STAMP): environment.lock pyproject.toml
	@test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --disable-pip-version-check --require-hashes -r environment.lock
	$(PY) -m pip install --quiet --disable-pip-version-check --no-deps -e .
	$(PY) -m ipykernel install --sys-prefix --name isolator --display-name "isolator (.venv)" >/dev/null
	@touch $@

env: $(STAMP)

# the report's PDF (rule report_pdf) prints with the system's Chromium: `chromium` installs it
reproduce: $(STAMP) chromium
	$(SNAKEMAKE)

# The browser test (tests/test_browser.py) and the report's PDF drive Debian's headless Chromium through
# Playwright (never `playwright install`: no browser download); pdfinfo (poppler-utils) counts the PDF's
# pages. Install both if missing (as root, or through sudo).
SUDO := $(shell [ "$$(id -u)" = 0 ] || echo sudo)
chromium:
	@(command -v chromium >/dev/null 2>&1 || command -v chromium-browser >/dev/null 2>&1) && \
	    command -v pdfinfo >/dev/null 2>&1 || \
	    ($(SUDO) apt-get update && $(SUDO) apt-get install -y --no-install-recommends chromium poppler-utils)

test: $(STAMP) chromium
	$(PY) -m pytest -q
	$(MAKE) --no-print-directory lint

# >= 10 000 hypothesis examples of the FK fuzz properties (make test runs a small profile of them).
fuzz: $(STAMP)
	HYPOTHESIS_PROFILE=fuzz $(PY) -m pytest -q -p no:cacheprovider tests/fk/test_fuzz.py

# Starts a single-node Slurm on loopback (installs slurm + munge from Debian if needed), runs the quick
# workflow through the Slurm executor and locally, compares, and tears the cluster down, also on failure.
test-cluster: $(STAMP)
	timeout --kill-after=60 $(CLUSTER_TIMEOUT) bash tests/cluster/test_cluster.sh

# On a Slurm login node: SBATCH_ACCOUNT / SBATCH_PARTITION from the environment (README, "Slurm").
cluster: $(STAMP)
	$(PY) -m snakemake --workflow-profile workflow/profiles/slurm

lint: $(STAMP)
	$(PY) -m ruff check src tests workflow/scripts bench
	$(PY) -m snakemake --lint

fig06 fig09 fig10 fig11 fig12 fig13 timing: $(STAMP)
	$(SNAKEMAKE) results/figures/$@.png

# the design study: the sweep figure, the conditioning maps and the paper's stages on the recommended layout
design: $(STAMP)
	$(SNAKEMAKE) results/figures/design.png results/figures/conditioning_map.png results/figures/recommended_fig12.png \
		results/figures/recommended_fig13.png results/design/recommended/timing/paper_case.csv

report: $(STAMP)
	$(SNAKEMAKE) results/report/index.html

report-pdf: $(STAMP) chromium
	$(SNAKEMAKE) results/report/report.pdf

# Snakemake's own HTML report of the last run (figures and key tables carry report() captions).
snakemake-report: $(STAMP)
	$(PY) -m snakemake --report results/report/snakemake-report.html

lock:
	$(PYTHON) -m venv .tools
	.tools/bin/python -m pip install --quiet --disable-pip-version-check uv
	.tools/bin/uv pip compile pyproject.toml --all-extras --generate-hashes --python-version 3.11.7 \
	    --output-file environment.lock --no-header --quiet
	@echo "environment.lock regenerated; run make reproduce or make test to re-sync .venv"

# Benchmarks (not tests): every bench/*.py writes results/bench/<name>.json and prints a table.
bench: $(STAMP)
	@mkdir -p results/bench
	$(SNAKEMAKE) results/singularity/polynomials_paper_table.json  # the grid benchmark evaluates these
	@set -e; for f in bench/*.py; do echo "== $$f"; $(PY) $$f; done

clean:
	find results -mindepth 1 ! -name README.md -exec rm -rf {} +
	rm -rf logs .snakemake

# numba's on-disk cache is keyed by the source file of each compiled function only: after editing a module
# whose kernels others call (e.g. src/isolator/fk/kernels.py), callers in other files keep the old code.
clean-numba:
	find src -name '*.nbi' -delete -o -name '*.nbc' -delete
