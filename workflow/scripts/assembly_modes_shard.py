"""Snakemake entry point of one assembly_modes shard: every mode of a sample of timing poses on one layout."""

from isolator.io import job_logger, write_csv
from isolator.stages import assembly_modes
from isolator.stages.common import job_section

sm = snakemake  # noqa: F821  (injected by Snakemake)
log = job_logger(sm.log[0], "assembly_modes_shard")
p = sm.params
# geometry and workspace: the config's, or those of the input geometry file (the recommended layout)
poses, answers = assembly_modes.run(
    p.layout, p.chunk, job_section(sm, "geometry"), job_section(sm, "workspace"), p.timing, p.modes,
    p.initial_guess, p.tolerance, p.max_iter,
)  # fmt: skip
write_csv(sm.output.poses, poses)
write_csv(sm.output.answers, answers)
log.info("%s chunk %s: %d poses, %d answers", p.layout, p.chunk, len(poses), len(answers))
