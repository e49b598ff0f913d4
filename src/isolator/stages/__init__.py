"""One module per Snakemake stage: ``run(...)`` takes parsed inputs and returns tables, verdicts, evidence.

The workflow's scripts only read the ``snakemake`` object, call a stage's ``run`` and
write its outputs; everything a stage computes lives here or below.
"""
