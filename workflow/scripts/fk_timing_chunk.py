"""Snakemake entry point of one fk_timing shard: sample poses, solve and time every solver (claim F4)."""

from isolator.io import job_logger, write_csv, write_json
from isolator.stages.common import job_section
from isolator.timing_study import run_chunk

sm = snakemake  # noqa: F821  (injected by Snakemake)
log = job_logger(sm.log[0], "fk_timing_chunk")
geometry_cfg = job_section(sm, "geometry")  # the config's, or the input geometry file's
rows, info = run_chunk(
    int(sm.params.chunk),
    int(sm.params.n_chunks),
    geometry_cfg,
    job_section(sm, "workspace"),
    sm.params.timing,
    float(sm.params.tolerance),
    int(sm.params.max_iter),
    sm.params.initial_guess,
)
write_csv(sm.output.rows, rows)
write_json(sm.output.info, info)
log.info(
    "chunk %s: %d rows, acceptance %.3f, tick %.4g GHz, timer overhead %.3g ns",
    sm.params.chunk,
    len(rows),
    info["acceptance"],
    info["tick_hz"] / 1e9,
    info["timer_overhead_ns"],
)
