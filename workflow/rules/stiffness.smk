# Stage: stiffness sizing of Sec. 4.1 (Eqs. 41-45) and the Fig. 6 ratio curve.


rule stiffness:
    input:
        registry=config["claims"]["registry"],
    output:
        sizing=report(
            "results/stiffness/sizing.csv", caption="../report/captions/sizing.rst", category="Tables", subcategory="Stiffness"
        ),
        ratio_curve="results/stiffness/ratio_curve.csv",
        verdicts="results/stiffness/verdicts.json",
    log:
        "logs/stiffness/stiffness.log",
    benchmark:
        "logs/benchmarks/stiffness/stiffness.tsv"
    params:
        geometry=config["geometry"],
        stiffness=config["stiffness"],
    conda:
        CONDA_ENV
    script:
        "../scripts/stiffness.py"


FINAL_TARGETS.extend(["results/stiffness/sizing.csv", "results/stiffness/ratio_curve.csv"])
VERDICT_FILES.append("results/stiffness/verdicts.json")
BENCHMARKS.append("logs/benchmarks/stiffness/stiffness.tsv")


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
