"""Snakemake entry point of the fk_timing merge: study table, summary, ratios, paper case, F4 verdict."""

import pandas as pd

from isolator.io import atomic_write_text, job_logger, write_csv
from isolator.ledger import load_registry, write_verdicts
from isolator.stages.common import job_section
from isolator.timing_study import f4_verdict, pair_ratios, paper_case_timing, summarize

sm = snakemake  # noqa: F821  (injected by Snakemake)
log = job_logger(sm.log[0], "fk_timing_merge")
geometry_cfg = job_section(sm, "geometry")  # the config's, or the input geometry file's
tcfg = sm.params.timing
# the study table is the chunks' rows concatenated as written (no re-formatting of the floats)
texts = []
for n, path in enumerate(sm.input.rows):
    with open(path, encoding="utf-8") as fh:
        lines = fh.read().splitlines(keepends=True)
    texts.append("".join(lines if n == 0 else lines[1:]))
atomic_write_text(sm.output.study, "".join(texts))
rows = pd.read_csv(sm.output.study)
log.info("%d rows from %d chunks", len(rows), len(sm.input.rows))
summary = summarize(rows, n_bins=int(tcfg["condition_bins"]))
boot = tcfg["bootstrap"]
ratios = pair_ratios(
    rows,
    n_boot=int(boot["resamples"]),
    seed=int(boot["seed"]),
    level=float(boot["level"]),
    n_bins=int(tcfg["condition_bins"]),
)
paper_case = paper_case_timing(
    geometry_cfg,
    sm.params.test_pose,
    sm.params.initial_guess,
    float(sm.params.tolerance),
    int(sm.params.max_iter),
    list(tcfg["methods"]),
    int(tcfg["paper_case_repeats"]),
)
write_csv(sm.output.summary, summary)
write_csv(sm.output.ratios, ratios)
write_csv(sm.output.paper_case, paper_case)
verdict = f4_verdict(summary, ratios, paper_case, load_registry(sm.input.registry))
write_verdicts(sm.output.verdicts, [verdict])
log.info("F4: %s - %s", verdict.verdict, verdict.evidence)
