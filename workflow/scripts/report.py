"""Snakemake entry point: the self-contained offline HTML report (isolator.stages.report.run)."""

import os

from isolator.io import atomic_write_text, job_logger
from isolator.stages.report import run

sm = snakemake  # noqa: F821  (injected by Snakemake)
log = job_logger(sm.log[0], "report")
out = run(
    template=sm.input.template,
    ledger=sm.input.ledger,
    errata=sm.input.errata,
    registry=sm.input.registry,
    notebooks=list(sm.input.notebooks),
    config_files=list(sm.params.config_files),
    sections=sm.input.sections,
    methods=sm.input.methods,
    run_config=dict(sm.params.run_config),
    benchmarks=list(sm.input.benchmarks),
    available=[str(p) for p in sm.input.section_files],
    root=os.getcwd(),
    log=log,
)
atomic_write_text(sm.output.html, out["html"])
atomic_write_text(sm.output.claims, out["claims"])
log.info("wrote %s and %s", sm.output.html, sm.output.claims)
