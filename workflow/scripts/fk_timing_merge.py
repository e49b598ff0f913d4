"""Snakemake entry point of the fk_timing merge: study table, summary, ratios, paper case, F4 verdict."""

from isolator.io import job_logger, write_csv
from isolator.ledger import load_registry, write_verdicts
from isolator.stages import fk_timing
from isolator.stages.common import job_section

sm = snakemake  # noqa: F821  (injected by Snakemake)
log = job_logger(sm.log[0], "fk_timing_merge")
p = sm.params
rows = fk_timing.read_rows(sm.input.rows)
fk_timing.write_rows(sm.output.study, rows)
log.info("%d rows from %d chunks", len(rows), len(sm.input.rows))
summary, ratios, paper_case, verdict = fk_timing.run_merge(
    rows, job_section(sm, "geometry"), p.timing, p.tolerance, p.max_iter, p.test_pose, p.initial_guess,
    load_registry(sm.input.registry),
)  # fmt: skip
for key, table in (("summary", summary), ("ratios", ratios), ("paper_case", paper_case)):
    write_csv(getattr(sm.output, key), table)
write_verdicts(sm.output.verdicts, [verdict])
log.info("F4: %s - %s", verdict.verdict, verdict.evidence)
