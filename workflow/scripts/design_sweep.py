"""Snakemake entry point of one design_study shard: every (alpha, beta) layout at one outrigger angle."""

from isolator.io import job_logger, write_csv
from isolator.stages import design

sm = snakemake  # noqa: F821  (injected by Snakemake)
log = job_logger(sm.log[0], "design_sweep")
p = sm.params
theta, rows = design.run_sweep(int(sm.wildcards.shard), p.geometry, p.stiffness, p.workspace, p.design)
write_csv(sm.output[0], rows)
log.info("theta %.3g deg: %d layouts, %d feasible, %d balanced, %d candidates", theta, len(rows), int(rows.feasible.sum()),
         int(rows.balanced.sum()), int(rows.candidate.sum()))
