# Stage: stiffness sizing of Sec. 4.1 (Eqs. 41-45) and the Fig. 6 ratio curve.


rule stiffness:
    input:
        registry=config["claims"]["registry"],
    output:
        sizing="results/stiffness/sizing.csv",
        ratio_curve="results/stiffness/ratio_curve.csv",
        verdicts="results/stiffness/verdicts.json",
    log:
        "logs/stiffness/stiffness.log",
    params:
        geometry=config["geometry"],
        stiffness=config["stiffness"],
    conda:
        CONDA_ENV
    script:
        "../scripts/stiffness.py"


FINAL_TARGETS.extend(["results/stiffness/sizing.csv", "results/stiffness/ratio_curve.csv"])
VERDICT_FILES.append("results/stiffness/verdicts.json")
