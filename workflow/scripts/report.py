"""Snakemake entry point: the self-contained offline HTML report (isolator.report.write_report)."""

import os

from isolator.io import job_logger
from isolator.report import write_report

sm = snakemake  # noqa: F821  (injected by Snakemake)
log = job_logger(sm.log[0], "report")
notebooks = list(sm.input.notebooks)
config_files = list(sm.params.config_files)
log.info("ledger %s, registry %s", sm.input.ledger, sm.input.registry)
log.info("notebooks %s", notebooks)
log.info("config files %s", config_files)
log.info("figures and tables shown %s", list(sm.input.section_files))
log.info("benchmarks %s", list(sm.input.benchmarks))
counts = write_report(
    sm.output.html,
    template=sm.input.template,
    ledger_path=sm.input.ledger,
    registry_path=sm.input.registry,
    notebooks=notebooks,
    config_files=config_files,
    root=os.getcwd(),
    claims_copy=sm.output.claims,
    sections_path=sm.input.sections,
    methods_path=sm.input.methods,
    run_config=dict(sm.params.run_config),
    benchmark_files=list(sm.input.benchmarks),
    available=[str(p) for p in sm.input.section_files],
)
log.info("verdict counts %s", counts)
log.info("wrote %s and %s", sm.output.html, sm.output.claims)
