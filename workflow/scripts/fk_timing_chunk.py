"""Snakemake entry point of one fk_timing shard: sample poses, solve and time every method (claim F4)."""

from isolator.io import job_logger, write_json
from isolator.stages import fk_timing
from isolator.stages.common import job_section

sm = snakemake  # noqa: F821  (injected by Snakemake)
log = job_logger(sm.log[0], "fk_timing_chunk")
p = sm.params
# geometry and workspace: the config's, or those of the input geometry file (the design study's layout)
rows, info = fk_timing.run(
    p.chunk, p.n_chunks, job_section(sm, "geometry"), job_section(sm, "workspace"), p.timing, p.initial_guess,
    p.tolerance, p.max_iter,
)  # fmt: skip
fk_timing.write_rows(sm.output.rows, rows)
write_json(sm.output.info, info)
log.info(
    "chunk %s: %d rows, acceptance %.3f, tick %.4g GHz, timer overhead %.3g ns",
    p.chunk, len(rows), info["acceptance"], info["tick_hz"] / 1e9, info["timer_overhead_ns"],
)  # fmt: skip
