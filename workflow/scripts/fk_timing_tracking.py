"""Snakemake entry point of the fk_timing tracking case: FK along a 1 kHz path, warm-started (issue 15)."""

from isolator.io import job_logger, write_csv
from isolator.stages import fk_timing
from isolator.stages.common import job_section

sm = snakemake  # noqa: F821  (injected by Snakemake)
log = job_logger(sm.log[0], "fk_timing_tracking")
p = sm.params
table = fk_timing.run_tracking(
    job_section(sm, "geometry"), job_section(sm, "workspace"), p.timing, p.tolerance, p.max_iter
)
write_csv(sm.output.tracking, table)
for r in table.itertuples():
    log.info(
        "%s: %d poses at %g Hz, updates mean %.2f (max %d), on the path %.1f %%",
        r.method, r.poses, r.rate_hz, r.updates_mean, r.updates_max, 100 * r.on_path_share,
    )  # fmt: skip
