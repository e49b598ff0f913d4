"""Snakemake entry point: distances from the nominal pose to the singular set versus orientation (Y3)."""

from isolator.io import job_logger, write_csv
from isolator.stages import singularity
from isolator.stages.common import job_section

sm = snakemake  # noqa: F821  (injected by Snakemake)
log = job_logger(sm.log[0], "singularity_margins")
tab = singularity.run_margins(sm.params.singularity, job_section(sm, "geometry"), sm.params.test_pose,
                              sm.params.initial_guess)
write_csv(sm.output[0], tab)
log.info("%d margin rows", len(tab))
