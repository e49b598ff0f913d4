# The self-contained offline HTML report: summary, claims ledger, one section per stage and figure
# (metadata in workflow/report/figures.yaml), the executed notebooks (NOTEBOOKS, filled by the figure
# rules), methods (workflow/report/methods.md) and provenance (git, versions, config sha256, CPU, wall
# time per stage from the BENCHMARKS files); built by isolator.stages.report. All lists are read through
# input functions at DAG time, so this file may be included before or after the stage rules.
# isolator.report.sections imports only the standard library (no numpy, sympy or numba) at parse time.
from isolator.report.sections import section_files


REPORT_SECTIONS = "workflow/report/figures.yaml"


rule report:
    input:
        notebooks=lambda wildcards: NOTEBOOKS,
        ledger="results/claims/claims.csv",
        errata="results/claims/errata.csv",
        registry=config["claims"]["registry"],
        template="workflow/report/template.html.j2",
        sections=REPORT_SECTIONS,
        methods="workflow/report/methods.md",
        # figures and tables named by figures.yaml that a stage of this workflow builds
        section_files=lambda wildcards: [
            p for p in section_files(Path(workflow.basedir, REPORT_SECTIONS)) if p in set(FINAL_TARGETS)
        ],
        benchmarks=lambda wildcards: BENCHMARKS,
    output:
        html="results/report/index.html",
        claims="results/report/claims.csv",
    log:
        "logs/report/report.log",
    benchmark:
        "logs/benchmarks/report/report.tsv"
    params:
        # config files of this run (configfile directive and --configfile), listed with sha256
        config_files=lambda wildcards: [str(p) for p in workflow.configfiles],
        run_config=lambda wildcards: dict(config),
    conda:
        CONDA_ENV
    script:
        "../scripts/report.py"


# The report printed to A4 by headless Chromium (Playwright, the system's chromium: `make chromium`), its
# pages counted by pdfinfo, whole and up to the end of the main text (limits: report_pages.json). Its
# benchmark is not in BENCHMARKS: the report lists those, and this rule runs after it.
rule report_pdf:
    input:
        "results/report/index.html",
    output:
        pdf="results/report/report.pdf",
        pages="results/report/report_pages.json",
    log:
        "logs/report/report_pdf.log",
    benchmark:
        "logs/benchmarks/report/report_pdf.tsv"
    conda:
        CONDA_ENV
    script:
        "../scripts/report_pdf.py"


FINAL_TARGETS.append("results/report/report.pdf")
