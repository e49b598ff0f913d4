# Shared helpers of the workflow: config validation (before any job) and target registries.
import sys
from pathlib import Path

from isolator.config import ConfigError, validate_config


try:
    validate_config(config)
except ConfigError as _err:
    # One line naming the key; no traceback, no job started, nothing touched.
    sys.stderr.write(f"config error: {_err}\n")
    sys.exit(1)


# The software environment of every rule: `make reproduce` builds it as the hashed .venv from
# environment.lock; with `--use-conda` Snakemake builds the same pins from this file instead.
CONDA_ENV = str(Path(workflow.basedir, "workflow", "envs", "isolator.yaml"))

# Registries each stage appends to.
FINAL_TARGETS = []  # files `rule all` must build
VERDICT_FILES = []  # results/<stage>/verdicts.json, merged into the claims ledger
NOTEBOOKS = []  # executed notebooks, assembled into the report
BENCHMARKS = []  # logs/benchmarks/<stage>/<name>.tsv of each rule (its benchmark directive), wall times in the report

# Local rules: under a cluster executor (workflow/profiles/slurm) these run on the submitting host, not
# as cluster jobs: the default target, claims ledger, report, merges of shards (a stage appends its
# merge rule's name here) and, found automatically at the end of the Snakefile by local_rule_names(),
# every rule writing under LOCAL_OUTPUT_DIRS (the figure and notebook rules, so none needs listing).
# Any other rule is a computing stage and becomes a cluster job; it declares `threads` and
# `resources` (mem_mb, runtime in minutes) when it needs more than the profile's defaults.
LOCAL_RULES = ["all", "claims", "report"]
LOCAL_OUTPUT_DIRS = ("results/figures/", "results/notebooks/", "results/report/")


def pose_param(name):
    """A pose of `config["poses"]` as a plain dict {P: [...], euler_deg: [...]}."""
    pose = config["poses"][name]
    return {"P": list(pose["P"]), "euler_deg": list(pose["euler_deg"])}


def local_rule_names(rules):
    """Names of the local rules, that is LOCAL_RULES and each rule with an output under LOCAL_OUTPUT_DIRS."""
    names = set(LOCAL_RULES)
    names.update(r.name for r in rules if any(str(o).startswith(LOCAL_OUTPUT_DIRS) for o in r.output))
    return sorted(names)


# Figure rules: one papermill notebook per figure group (notebooks/<name>.ipynb, first code cell tagged
# `parameters`), executed by workflow/scripts/run_notebook.py with the named kernel "isolator".
#
# Convention, followed by every figure rule --
#   input:  notebook=<template>, plus one named input per data file the notebook reads;
#   output: notebook=results/notebooks/<name>.ipynb, plus one named output per figure file;
#   params: parameters=notebook_parameters()  -> every named input and output except `notebook`
#           becomes a papermill parameter OF THE SAME NAME, so the template's `parameters` cell must
#           define exactly those names (extra constant parameters: notebook_parameters(dpi=150)).
#   Then register the executed notebook in NOTEBOOKS (the report renders it) and the figure files
#   in FINAL_TARGETS.
# Cells tagged `hide-input` show only their outputs in the report; `remove-cell` drops a cell.


def notebook_parameters(**extra):
    """Params function of a figure rule: papermill parameters from its named inputs/outputs (minus `notebook`).

    Every named input and output except `notebook` becomes a parameter of the same name, so the
    template's `parameters` cell defines exactly those names; `extra` adds constants.
    """

    def _parameters(wildcards, input, output):
        params = {k: str(v) for k, v in input.items() if k != "notebook"}
        clash = sorted(set(params) & {k for k, _ in output.items()})
        if clash:
            raise ValueError(f"notebook rule: names used for both an input and an output: {clash}")
        params.update({k: str(v) for k, v in output.items() if k != "notebook"})
        params.update(extra)
        return params

    return _parameters
