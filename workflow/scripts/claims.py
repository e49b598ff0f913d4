"""Snakemake entry point of the claims ledger: registry + every stage's verdicts -> claims.csv."""

from isolator.io import job_logger
from isolator.ledger import write_errata, write_ledger
from isolator.stages.claims import run

sm = snakemake  # noqa: F821  (injected by Snakemake)
log = job_logger(sm.log[0], "claims")
out = run(sm.input.registry, list(sm.input.verdicts), sm.input.errata)
write_ledger(sm.output.ledger, out["rows"])
write_errata(sm.output.errata, out["errata"])
log.info("ledger: %s; reproduced %s", out["counts"], out["errata_counts"])
