"""Snakemake entry point: merge the workspace shards into the summary and the orientation-origin findings."""

import pandas as pd

from isolator.io import job_logger, write_csv
from isolator.stages import workspace

sm = snakemake  # noqa: F821  (injected by Snakemake)
log = job_logger(sm.log[0], "workspace_merge")
summary = workspace.run_merge([pd.read_csv(f, keep_default_na=False, na_values=[""]) for f in sm.input.rows])
write_csv(sm.output.summary, summary)
findings = workspace.origin_findings(summary)
write_csv(sm.output.origin, findings)
log.info("%d summary rows; %s", len(summary), findings[["geometry", "position_mm", "finding"]].to_dict("records"))
