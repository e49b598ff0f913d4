# Stage: the claims ledger, one row per registry claim (pending where no stage decided it).


rule claims:
    input:
        registry=config["claims"]["registry"],
        verdicts=VERDICT_FILES,
    output:
        report("results/claims/claims.csv", caption="../report/captions/claims.rst", category="Claims"),
    log:
        "logs/claims/claims.log",
    benchmark:
        "logs/benchmarks/claims/claims.tsv"
    conda:
        CONDA_ENV
    script:
        "../scripts/claims.py"
BENCHMARKS.append("logs/benchmarks/claims/claims.tsv")
