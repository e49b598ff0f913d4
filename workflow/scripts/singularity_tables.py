"""Snakemake entry point: merge the per-geometry polynomial tables into polynomials.csv / origin_values.csv."""

import pandas as pd

from isolator.io import job_logger, write_csv

sm = snakemake  # noqa: F821  (injected by Snakemake)
log = job_logger(sm.log[0], "singularity_tables")
polys = pd.concat([pd.read_csv(p) for p in sm.input.csv], ignore_index=True)
origin = pd.concat([pd.read_csv(p, dtype={"value_at_origin": str}) for p in sm.input.origin], ignore_index=True)
write_csv(sm.output.csv, polys)
write_csv(sm.output.origin, origin)
log.info("%d polynomials, %d origin values", len(polys), len(origin))
