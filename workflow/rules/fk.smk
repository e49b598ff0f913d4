# Stage: forward-kinematics convergence of Sec. 4.3-4.4 (Eqs. 32-40) and Figs. 9-11.

from isolator.fk.methods import METHODS  # the registry of the FK methods (stdlib only: no heavy import)

FK_METHODS = list(METHODS)


rule fk_convergence:
    input:
        registry=config["claims"]["registry"],
    output:
        traces=expand("results/fk/trace_{method}.csv", method=FK_METHODS),
        convergence=report(
            "results/fk/convergence.csv", caption="../report/captions/convergence.rst", category="Tables", subcategory="FK"
        ),
        operations="results/fk/operation_counts.csv",
        eq40_checks="results/fk/eq40_checks.csv",
        certificates="results/fk/certificates.csv",
        verdicts="results/fk/verdicts.json",
    log:
        "logs/fk/fk_convergence.log",
    benchmark:
        "logs/benchmarks/fk/fk_convergence.tsv"
    params:
        geometry=config["geometry"],
        test_pose=pose_param("test_pose"),
        initial_guess=pose_param("initial_guess"),
        tolerance=config["fk"]["tolerance"],
        max_iter=config["fk"]["max_iter"],
        methods=FK_METHODS,
    conda:
        CONDA_ENV
    script:
        "../scripts/fk_convergence.py"


rule fig09_11:
    input:
        notebook="notebooks/fig09_11_convergence.ipynb",
        **{f"trace_{m}": f"results/fk/trace_{m}.csv" for m in FK_METHODS},
        convergence="results/fk/convergence.csv",
    output:
        notebook="results/notebooks/fig09_11_convergence.ipynb",
        fig09_png=report(
            "results/figures/fig09.png", caption="../report/captions/fig09.rst", category="Figures", subcategory="Fig. 9"
        ),
        fig09_svg="results/figures/fig09.svg",
        fig10_png=report(
            "results/figures/fig10.png", caption="../report/captions/fig10.rst", category="Figures", subcategory="Fig. 10"
        ),
        fig10_svg="results/figures/fig10.svg",
        fig11_png=report(
            "results/figures/fig11.png", caption="../report/captions/fig11.rst", category="Figures", subcategory="Fig. 11"
        ),
        fig11_svg="results/figures/fig11.svg",
    log:
        "logs/figures/fig09_11.log",
    benchmark:
        "logs/benchmarks/figures/fig09_11.tsv"
    params:
        parameters=notebook_parameters(test_pose=pose_param("test_pose")),
    conda:
        CONDA_ENV
    script:
        "../scripts/run_notebook.py"


FINAL_TARGETS.extend(
    expand("results/fk/trace_{method}.csv", method=FK_METHODS)
    + ["results/fk/convergence.csv", "results/fk/operation_counts.csv", "results/fk/eq40_checks.csv"]
    + ["results/fk/certificates.csv"]
    + [f"results/figures/fig{n}.{ext}" for n in ("09", "10", "11") for ext in ("png", "svg")]
)
VERDICT_FILES.append("results/fk/verdicts.json")
NOTEBOOKS.append("results/notebooks/fig09_11_convergence.ipynb")
BENCHMARKS.append("logs/benchmarks/fk/fk_convergence.tsv")
BENCHMARKS.append("logs/benchmarks/figures/fig09_11.tsv")
