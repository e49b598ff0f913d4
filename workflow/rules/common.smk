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


# Stage rule files, included by the Snakefile in this order (report last).
STAGE_RULE_FILES = [
    str(p)
    for p in sorted(Path(workflow.basedir, "workflow", "rules").glob("*.smk"))
    if p.name not in {"common.smk", "claims.smk", "report.smk"}
] + [
    str(Path(workflow.basedir, "workflow", "rules", name))
    for name in ("claims.smk", "report.smk")
    if Path(workflow.basedir, "workflow", "rules", name).exists()
]

# The software environment of every rule: `make reproduce` builds it as the hashed .venv from
# environment.lock; with `--use-conda` Snakemake builds the same pins from this file instead.
CONDA_ENV = str(Path(workflow.basedir, "workflow", "envs", "isolator.yaml"))

# Registries each stage appends to.
FINAL_TARGETS = []  # files `rule all` must build
VERDICT_FILES = []  # results/<stage>/verdicts.json, merged into the claims ledger
NOTEBOOKS = []  # executed notebooks, assembled into the report


def pose_param(name):
    """A pose of `config["poses"]` as a plain dict {P: [...], euler_deg: [...]}."""
    pose = config["poses"][name]
    return {"P": list(pose["P"]), "euler_deg": list(pose["euler_deg"])}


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
