"""Snakemake entry point of the claims ledger: registry + every stage's verdicts -> claims.csv."""

from collections import Counter

from isolator.io import job_logger
from isolator.ledger import build_ledger, load_registry, write_ledger

sm = snakemake  # noqa: F821  (injected by Snakemake)
log = job_logger(sm.log[0], "claims")
rows = build_ledger(load_registry(sm.input.registry), list(sm.input.verdicts))
write_ledger(sm.output[0], rows)
log.info("ledger: %s", dict(Counter(r["verdict"] for r in rows)))
