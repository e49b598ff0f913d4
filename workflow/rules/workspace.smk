# Stage: reachable workspace and orientation capability under the leg stroke (issue 17; the paper's "further
# research", Sec. 6 and Conclusion 3), sharded by geometry x kind (isolator.stages.workspace, isolator.reach).
# Geometries: the Sec. 4.1 table, the Sec. 2.2 formulas, the design study's recommended layout (its file as the
# input `geometry`, read by isolator.stages.common.job_section, as the design reuse of the timing stage) and a
# custom geometry of the config by its name. Included after design.smk (REC_GEOMETRY). Nothing heavy imported here.

WS_GEOMETRIES = list(
    dict.fromkeys(
        ["paper_table", "paper_formula", "recommended"]
        + ([config["geometry"].get("name", "custom")] if config["geometry"]["variant"] == "custom" else [])
    )
)
WS_KINDS = ["constant_orientation", "orientation", "orientation_capability"]  # isolator.reach.KINDS
WS_SHARDS = [f"{g}_{k}" for g in WS_GEOMETRIES for k in WS_KINDS]


rule workspace_shard:
    input:
        # the recommended layout's file as the named input `geometry`; the other geometries come from the config
        unpack(lambda wildcards: {"geometry": REC_GEOMETRY} if wildcards.ws_geometry == "recommended" else {}),
    output:
        rows="results/workspace/shard_{ws_geometry}_{ws_kind}.csv",
        arrays="results/workspace/shard_{ws_geometry}_{ws_kind}.npz",
    log:
        "logs/workspace/shard_{ws_geometry}_{ws_kind}.log",
    benchmark:
        "logs/benchmarks/workspace/shard_{ws_geometry}_{ws_kind}.tsv"
    wildcard_constraints:
        ws_geometry="|".join(WS_GEOMETRIES),
        ws_kind="|".join(WS_KINDS),
    params:
        geometry=config["geometry"],
        workspace=config["workspace"],
        reach=config["reach"],
        test_pose=pose_param("test_pose"),
        initial_guess=pose_param("initial_guess"),
    threads: 1
    resources:
        mem_mb=3000,
        runtime=20,
    conda:
        CONDA_ENV
    script:
        "../scripts/workspace_shard.py"


rule workspace_merge:
    input:
        rows=expand("results/workspace/shard_{shard}.csv", shard=WS_SHARDS),
    output:
        summary="results/workspace/summary.csv",
        origin="results/workspace/origin.csv",
    log:
        "logs/workspace/merge.log",
    benchmark:
        "logs/benchmarks/workspace/merge.tsv"
    conda:
        CONDA_ENV
    script:
        "../scripts/workspace_merge.py"


rule fig_workspace:
    input:
        notebook="notebooks/workspace.ipynb",
        summary="results/workspace/summary.csv",
        table_positions="results/workspace/shard_paper_table_constant_orientation.npz",
        recommended_positions="results/workspace/shard_recommended_constant_orientation.npz",
        table_orientations="results/workspace/shard_paper_table_orientation.npz",
        recommended_orientations="results/workspace/shard_recommended_orientation.npz",
        table_capability="results/workspace/shard_paper_table_orientation_capability.npz",
        recommended_capability="results/workspace/shard_recommended_orientation_capability.npz",
    output:
        notebook="results/notebooks/workspace.ipynb",
        workspace_png=report(
            "results/figures/workspace.png", caption="../report/captions/workspace.rst", category="Figures",
            subcategory="Workspace",
        ),
        workspace_svg="results/figures/workspace.svg",
        capability_png=report(
            "results/figures/orientation_capability.png", caption="../report/captions/workspace_capability.rst",
            category="Figures", subcategory="Workspace",
        ),
        capability_svg="results/figures/orientation_capability.svg",
    log:
        "logs/figures/workspace.log",
    benchmark:
        "logs/benchmarks/figures/workspace.tsv"
    params:
        parameters=notebook_parameters(),
    conda:
        CONDA_ENV
    script:
        "../scripts/run_notebook.py"


NOTEBOOKS.append("results/notebooks/workspace.ipynb")
FINAL_TARGETS.extend(
    [
        "results/workspace/summary.csv",
        "results/workspace/origin.csv",
        "results/figures/workspace.png",
        "results/figures/workspace.svg",
        "results/figures/orientation_capability.png",
        "results/figures/orientation_capability.svg",
    ]
    + expand("results/workspace/shard_{shard}.npz", shard=WS_SHARDS)
)
LOCAL_RULES.append("workspace_merge")
BENCHMARKS.extend(
    expand("logs/benchmarks/workspace/shard_{shard}.tsv", shard=WS_SHARDS)
    + ["logs/benchmarks/workspace/merge.tsv", "logs/benchmarks/figures/workspace.tsv"]
)
