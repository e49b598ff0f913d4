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
