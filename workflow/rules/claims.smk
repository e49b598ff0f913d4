# Stage: the claims ledger, one row per registry claim (pending where no stage decided it).


rule claims:
    input:
        registry=config["claims"]["registry"],
        errata=config["claims"]["errata"],
        verdicts=VERDICT_FILES,
    output:
        ledger=report("results/claims/claims.csv", caption="../report/captions/claims.rst", category="Claims"),
        errata="results/claims/errata.csv",
    log:
        "logs/claims/claims.log",
    benchmark:
        "logs/benchmarks/claims/claims.tsv"
    conda:
        CONDA_ENV
    script:
        "../scripts/claims.py"
BENCHMARKS.append("logs/benchmarks/claims/claims.tsv")
