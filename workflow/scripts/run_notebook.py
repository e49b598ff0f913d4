"""Snakemake entry point: execute a papermill notebook template into an executed notebook.

Reads ``snakemake.input.notebook`` (the template, with a cell tagged ``parameters``), injects
``snakemake.params.parameters`` (a dict; paths relative to the project root) and writes the executed
notebook to ``snakemake.output.notebook``. The kernel is the named kernel ``isolator`` registered in the
venv by the Makefile (``python -m ipykernel install --sys-prefix --name isolator``). The kernel runs in
the project root (the Snakemake working directory), so the notebook opens the same relative paths as
the rule declares. Every other declared output (the figure files) must exist afterwards. Papermill's
log, including the notebook's cell outputs, goes to ``snakemake.log[0]``.
"""

import logging
import os
from pathlib import Path

import papermill

KERNEL = "isolator"

sm = snakemake  # noqa: F821  (injected by Snakemake)

Path(sm.log[0]).parent.mkdir(parents=True, exist_ok=True)
logging.basicConfig(  # root logger, so papermill's own log lands in the job log too
    filename=sm.log[0],
    filemode="w",
    level=logging.INFO,
    format="%(asctime)s %(levelname)s %(name)s: %(message)s",
    force=True,
)
log = logging.getLogger("isolator.run_notebook")
parameters = dict(sm.params.parameters)
root = Path(os.getcwd()).resolve()
log.info("%s -> %s (kernel %s, cwd %s)", sm.input.notebook, sm.output.notebook, KERNEL, root)
log.info("parameters %s", parameters)
for out in sm.output:
    Path(out).parent.mkdir(parents=True, exist_ok=True)
papermill.execute_notebook(
    sm.input.notebook,
    sm.output.notebook,
    parameters=parameters,
    kernel_name=KERNEL,
    cwd=str(root),
    log_output=True,
    progress_bar=False,
)
missing = [str(p) for p in sm.output if not Path(p).is_file()]
if missing:
    raise RuntimeError(f"notebook {sm.input.notebook} ran but did not write the declared outputs {missing}")
log.info("wrote %s", list(sm.output))
