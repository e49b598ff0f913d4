"""Snakemake entry point: claims J1, Y1-Y5 from the singularity stage's tables."""

from isolator.io import job_logger
from isolator.ledger import load_registry, write_verdicts
from isolator.stages import singularity

sm = snakemake  # noqa: F821  (injected by Snakemake)
log = job_logger(sm.log[0], "singularity_verdicts")
verdicts = singularity.run_verdicts(dict(sm.input.items()), load_registry(sm.input.registry))
write_verdicts(sm.output[0], verdicts)
for v in verdicts:
    log.info("%s: %s", v.id, v.verdict)
