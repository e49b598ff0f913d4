# Stage: timing and robustness of the FK solvers over random poses (Sec. 4.4, claim F4), sharded by chunk.
# Chunk i samples its own poses with SeedSequence(workspace.seed).spawn(n_chunks)[i]; the merge writes the
# study table, the summary, the pairwise speed ratios, the paper's test case timed with the same harness,
# and the F4 verdict; the tracking job, FK along a smooth 1 kHz path warm-started from the previous answer.
# Per-row tables (chunks, the study) are binary (.npz, isolator.io.write_table); the summaries are CSV.
# Timing columns (time_*) are volatile (isolator.compare.VOLATILE).

TIMING_CHUNKS = list(range(config["timing"]["n_chunks"]))


rule fk_timing_chunk:
    input:
        registry=config["claims"]["registry"],
    output:
        rows="results/timing/chunk_{i}.npz",
        info="results/timing/chunk_{i}.json",
    log:
        "logs/timing/fk_timing_chunk_{i}.log",
    benchmark:
        "logs/benchmarks/timing/fk_timing_chunk_{i}.tsv"
    params:
        chunk=lambda wildcards: int(wildcards.i),
        n_chunks=config["timing"]["n_chunks"],
        geometry=config["geometry"],
        workspace=config["workspace"],
        timing=config["timing"],
        tolerance=config["fk"]["tolerance"],
        max_iter=config["fk"]["max_iter"],
        initial_guess=pose_param("initial_guess"),
    threads: 1
    resources:
        mem_mb=2000,
        runtime=30,
    conda:
        CONDA_ENV
    script:
        "../scripts/fk_timing_chunk.py"


rule fk_timing_merge:
    input:
        rows=expand("results/timing/chunk_{i}.npz", i=TIMING_CHUNKS),
        info=expand("results/timing/chunk_{i}.json", i=TIMING_CHUNKS),
        registry=config["claims"]["registry"],
    output:
        study="results/timing/fk_study.npz",
        summary="results/timing/summary.csv",
        ratios="results/timing/ratios.csv",
        paper_case="results/timing/paper_case.csv",
        verdicts="results/timing/verdicts.json",
    log:
        "logs/timing/fk_timing_merge.log",
    benchmark:
        "logs/benchmarks/timing/fk_timing_merge.tsv"
    params:
        geometry=config["geometry"],
        timing=config["timing"],
        tolerance=config["fk"]["tolerance"],
        max_iter=config["fk"]["max_iter"],
        test_pose=pose_param("test_pose"),
        initial_guess=pose_param("initial_guess"),
    threads: 1
    resources:
        mem_mb=6000,
        runtime=30,
    conda:
        CONDA_ENV
    script:
        "../scripts/fk_timing_merge.py"


rule fk_timing_tracking:
    output:
        tracking="results/timing/tracking.csv",
    log:
        "logs/timing/fk_timing_tracking.log",
    benchmark:
        "logs/benchmarks/timing/fk_timing_tracking.tsv"
    params:
        geometry=config["geometry"],
        workspace=config["workspace"],
        timing=config["timing"],
        tolerance=config["fk"]["tolerance"],
        max_iter=config["fk"]["max_iter"],
    threads: 1
    resources:
        mem_mb=2000,
        runtime=30,
    conda:
        CONDA_ENV
    script:
        "../scripts/fk_timing_tracking.py"


rule fig_timing:
    input:
        notebook="notebooks/timing_study.ipynb",
        study="results/timing/fk_study.npz",
        summary="results/timing/summary.csv",
        paper_case="results/timing/paper_case.csv",
        tracking="results/timing/tracking.csv",
    output:
        notebook="results/notebooks/timing_study.ipynb",
        timing_png=report(
            "results/figures/timing.png", caption="../report/captions/timing.rst", category="Figures", subcategory="Timing"
        ),
        timing_svg="results/figures/timing.svg",
    log:
        "logs/figures/timing.log",
    benchmark:
        "logs/benchmarks/figures/timing.tsv"
    params:
        parameters=notebook_parameters(),
    conda:
        CONDA_ENV
    script:
        "../scripts/run_notebook.py"


FINAL_TARGETS.extend(
    [
        "results/timing/fk_study.npz",
        "results/timing/summary.csv",
        "results/timing/ratios.csv",
        "results/timing/paper_case.csv",
        "results/timing/tracking.csv",
        "results/figures/timing.png",
        "results/figures/timing.svg",
    ]
)
VERDICT_FILES.append("results/timing/verdicts.json")
LOCAL_RULES.append("fk_timing_merge")
# the report shows the timing study right after Figs. 9-11
NOTEBOOKS.insert(
    (NOTEBOOKS.index("results/notebooks/fig09_11_convergence.ipynb") + 1)
    if "results/notebooks/fig09_11_convergence.ipynb" in NOTEBOOKS
    else len(NOTEBOOKS),
    "results/notebooks/timing_study.ipynb",
)
BENCHMARKS.extend(
    expand("logs/benchmarks/timing/fk_timing_chunk_{i}.tsv", i=TIMING_CHUNKS)
    + ["logs/benchmarks/timing/fk_timing_merge.tsv", "logs/benchmarks/timing/fk_timing_tracking.tsv"]
    + ["logs/benchmarks/figures/timing.tsv"]
)
