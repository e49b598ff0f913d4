# The self-contained offline HTML report: summary, claims ledger, one section per executed notebook
# (NOTEBOOKS, filled by the figure rules), provenance (git, versions, config files with sha256).
# The notebook list is read through an input function at DAG time, so this file may be included
# before or after the figure rules. The lead adds "results/report/index.html" to rule all.


rule report:
    input:
        notebooks=lambda wildcards: NOTEBOOKS,
        ledger="results/claims/claims.csv",
        registry=config["claims"]["registry"],
        template="workflow/report/template.html.j2",
    output:
        html="results/report/index.html",
        claims="results/report/claims.csv",
    log:
        "logs/report/report.log",
    params:
        # config files of this run (configfile directive and --configfile), listed with sha256
        config_files=lambda wildcards: [str(p) for p in workflow.configfiles],
    conda:
        CONDA_ENV
    script:
        "../scripts/report.py"
