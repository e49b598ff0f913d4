"""Snakemake entry point: execute a papermill notebook template (isolator.report.notebook.execute_notebook).

Injects ``snakemake.params.parameters`` (paths relative to the project root, the kernel's working
directory) into ``snakemake.input.notebook`` and writes ``snakemake.output.notebook``; every other
declared output (the figure files) must exist afterwards. Papermill's log, with the notebook's cell
outputs, goes to ``snakemake.log[0]``.
"""

import os

from isolator.io import job_logger
from isolator.report.notebook import execute_notebook

sm = snakemake  # noqa: F821  (injected by Snakemake)
log = job_logger(sm.log[0], "run_notebook", capture=("papermill",))
execute_notebook(
    sm.input.notebook,
    sm.output.notebook,
    dict(sm.params.parameters),
    outputs=list(sm.output),
    cwd=os.getcwd(),
    log=log,
)
