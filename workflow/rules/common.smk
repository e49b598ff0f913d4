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

# Registries each stage appends to.
FINAL_TARGETS = []  # files `rule all` must build
VERDICT_FILES = []  # results/<stage>/verdicts.json, merged into the claims ledger
NOTEBOOKS = []  # executed notebooks, assembled into the report


def pose_param(name):
    """A pose of `config["poses"]` as a plain dict {P: [...], euler_deg: [...]}."""
    pose = config["poses"][name]
    return {"P": list(pose["P"]), "euler_deg": list(pose["euler_deg"])}
