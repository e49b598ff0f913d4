"""Snakemake entry point: claims J1, Y1-Y5 from the singularity stage's tables."""

import json

import pandas as pd

from isolator.io import job_logger
from isolator.ledger import load_registry, write_verdicts
from isolator.singularity import singularity_verdicts

sm = snakemake  # noqa: F821  (injected by Snakemake)
log = job_logger(sm.log[0], "singularity_verdicts")
with open(sm.input.relation, encoding="utf-8") as fh:
    relation = json.load(fh)
verdicts = singularity_verdicts(
    pd.read_csv(sm.input.polynomials),
    relation,
    pd.read_csv(sm.input.conditioning),
    pd.read_csv(sm.input.margins),
    pd.read_csv(sm.input.exact_dets),
    pd.read_csv(sm.input.origin, dtype={"value_at_origin": str}),
    load_registry(sm.input.registry),
)
write_verdicts(sm.output[0], verdicts)
for v in verdicts:
    log.info("%s: %s", v.id, v.verdict)
