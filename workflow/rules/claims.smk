# Stage: the claims ledger, one row per registry claim (pending where no stage decided it).


rule claims:
    input:
        registry=config["claims"]["registry"],
        verdicts=VERDICT_FILES,
    output:
        "results/claims/claims.csv",
    log:
        "logs/claims/claims.log",
    conda:
        CONDA_ENV
    script:
        "../scripts/claims.py"
