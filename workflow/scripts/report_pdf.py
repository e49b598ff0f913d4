"""Snakemake entry point: the report printed to an A4 PDF and its pages counted (isolator.stages.report.pdf)."""

import json

from isolator.io import atomic_write_text, job_logger
from isolator.stages.report import pdf

sm = snakemake  # noqa: F821  (injected by Snakemake)
log = job_logger(sm.log[0], "report_pdf")
pages = pdf(sm.input[0], sm.output.pdf, log=log)
atomic_write_text(sm.output.pages, json.dumps(pages, indent=1, sort_keys=True) + "\n")
