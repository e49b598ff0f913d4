"""Snakemake entry point: merge the per-geometry polynomial tables into polynomials.csv / origin_values.csv."""

from isolator.io import job_logger, write_csv
from isolator.stages import singularity

sm = snakemake  # noqa: F821  (injected by Snakemake)
log = job_logger(sm.log[0], "singularity_tables")
polys, origin = singularity.run_tables(sm.input.csv, sm.input.origin)
write_csv(sm.output.csv, polys)
write_csv(sm.output.origin, origin)
log.info("%d polynomials, %d origin values", len(polys), len(origin))
