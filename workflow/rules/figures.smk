# Figures: one papermill notebook per figure group (notebooks/<name>.ipynb, first code cell tagged
# `parameters`), executed by workflow/scripts/run_notebook.py with the named kernel "isolator".
#
# Convention (every figure rule follows it):
#   input:  notebook=<template>, plus one named input per data file the notebook reads;
#   output: notebook=results/notebooks/<name>.ipynb, plus one named output per figure file;
#   params: parameters=notebook_parameters()  -> every named input and output except `notebook`
#           becomes a papermill parameter OF THE SAME NAME, so the template's `parameters` cell must
#           define exactly those names (extra constant parameters: notebook_parameters(dpi=150)).
#   Then register the executed notebook in NOTEBOOKS (the report renders it) and the figure files
#   in FINAL_TARGETS.
# Cells tagged `hide-input` show only their outputs in the report; `remove-cell` drops a cell.


rule fig06:
    input:
        notebook="notebooks/fig06_stiffness.ipynb",
        ratio_curve="results/stiffness/ratio_curve.csv",
        sizing="results/stiffness/sizing.csv",
    output:
        notebook="results/notebooks/fig06_stiffness.ipynb",
        out_png=report("results/figures/fig06.png", caption="../report/captions/fig06.rst", category="Figures", subcategory="Fig. 6"),
        out_svg="results/figures/fig06.svg",
    log:
        "logs/figures/fig06.log",
    benchmark:
        "logs/benchmarks/figures/fig06.tsv"
    params:
        parameters=notebook_parameters(),
    conda:
        CONDA_ENV
    script:
        "../scripts/run_notebook.py"


NOTEBOOKS.append("results/notebooks/fig06_stiffness.ipynb")
FINAL_TARGETS.extend(["results/figures/fig06.png", "results/figures/fig06.svg"])
BENCHMARKS.append("logs/benchmarks/figures/fig06.tsv")
