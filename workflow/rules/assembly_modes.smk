# Stage: every assembly mode (issue 14, beyond the paper). For each layout (the Sec. 4.1 table, the Sec. 2.2
# formula, the design study's recommended one) and shard i: the first assembly_modes.poses_per_chunk poses of
# timing chunk i (the timing study's poses and guesses), all their modes by homotopy continuation
# (isolator.fk.homotopy) and what each Newton-type method returns from each guess. The merge adds the
# paper's test case. Included after design.smk (it reads REC_GEOMETRY and REC_TIMING); nothing heavy here.

MODES = config["assembly_modes"]
MODES_CHUNKS = list(range(MODES["n_chunks"]))
MODES_LAYOUTS = list(MODES["layouts"])
# the paper's layouts with the config's envelope (h, u, d, s, theta_deg); recommended: the config's geometry
# section, overlaid by the input `geometry` (results/design/recommended.yaml)
MODES_ENVELOPE = {k: config["geometry"][k] for k in ("h", "u", "d", "s", "theta_deg")}
MODES_GEOMETRY = {k: dict(MODES_ENVELOPE, variant=k) if k != "recommended" else config["geometry"] for k in MODES_LAYOUTS}


rule assembly_modes_shard:
    input:
        unpack(lambda wildcards: {"geometry": REC_GEOMETRY} if wildcards.layout == "recommended" else {}),
    output:
        poses="results/assembly_modes/poses_{layout}_{i}.csv",
        answers="results/assembly_modes/answers_{layout}_{i}.csv",
    log:
        "logs/assembly_modes/shard_{layout}_{i}.log",
    benchmark:
        "logs/benchmarks/assembly_modes/shard_{layout}_{i}.tsv"
    wildcard_constraints:
        layout="|".join(MODES_LAYOUTS),
        i=r"\d+",
    params:
        layout=lambda wildcards: wildcards.layout,
        chunk=lambda wildcards: int(wildcards.i),
        geometry=lambda wildcards: MODES_GEOMETRY[wildcards.layout],
        workspace=config["workspace"],
        timing=lambda wildcards: REC_TIMING if wildcards.layout == "recommended" else config["timing"],
        modes=MODES,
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
        "../scripts/assembly_modes_shard.py"


rule assembly_modes_merge:
    input:
        poses=expand("results/assembly_modes/poses_{layout}_{i}.csv", layout=MODES_LAYOUTS, i=MODES_CHUNKS),
        answers=expand("results/assembly_modes/answers_{layout}_{i}.csv", layout=MODES_LAYOUTS, i=MODES_CHUNKS),
        recommended=REC_GEOMETRY if "recommended" in MODES_LAYOUTS else [],
    output:
        poses="results/assembly_modes/poses.csv",
        answers="results/assembly_modes/answers.csv",
        summary="results/assembly_modes/summary.csv",
        shares="results/assembly_modes/shares.csv",
        paper_case="results/assembly_modes/paper_case.csv",
    log:
        "logs/assembly_modes/merge.log",
    benchmark:
        "logs/benchmarks/assembly_modes/merge.tsv"
    params:
        geometries={k: v for k, v in MODES_GEOMETRY.items() if k != "recommended"},
        methods=config["timing"]["methods"],
        tolerance=config["fk"]["tolerance"],
        max_iter=config["fk"]["max_iter"],
        test_pose=pose_param("test_pose"),
        initial_guess=pose_param("initial_guess"),
    threads: 1
    resources:
        mem_mb=2000,
        runtime=30,
    conda:
        CONDA_ENV
    script:
        "../scripts/assembly_modes_merge.py"


rule fig_modes:
    input:
        notebook="notebooks/assembly_modes.ipynb",
        poses="results/assembly_modes/poses.csv",
        shares="results/assembly_modes/shares.csv",
    output:
        notebook="results/notebooks/assembly_modes.ipynb",
        modes_png=report(
            "results/figures/modes.png", caption="../report/captions/modes.rst", category="Figures", subcategory="Modes"
        ),
        modes_svg="results/figures/modes.svg",
    log:
        "logs/figures/modes.log",
    benchmark:
        "logs/benchmarks/figures/modes.tsv"
    params:
        parameters=notebook_parameters(),
    conda:
        CONDA_ENV
    script:
        "../scripts/run_notebook.py"


FINAL_TARGETS.extend(
    [
        "results/assembly_modes/poses.csv",
        "results/assembly_modes/answers.csv",
        "results/assembly_modes/summary.csv",
        "results/assembly_modes/shares.csv",
        "results/assembly_modes/paper_case.csv",
        "results/figures/modes.png",
        "results/figures/modes.svg",
    ]
)
LOCAL_RULES.append("assembly_modes_merge")
NOTEBOOKS.append("results/notebooks/assembly_modes.ipynb")
BENCHMARKS.extend(
    expand("logs/benchmarks/assembly_modes/shard_{layout}_{i}.tsv", layout=MODES_LAYOUTS, i=MODES_CHUNKS)
    + ["logs/benchmarks/assembly_modes/merge.tsv", "logs/benchmarks/figures/modes.tsv"]
)
