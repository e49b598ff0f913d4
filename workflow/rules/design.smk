# Stage: design study, beyond the paper (issue 9). The joint-layout family of isolator.geometry.layout_family
# in the paper's installation envelope, swept over (alpha, beta) with one shard per outrigger angle theta;
# the merge picks the recommended layout (best worst-case conditioning subject to the stiffness balance)
# and writes it as a config overlay, results/design/recommended.yaml. The paper's singularity and timing
# stages then run again on that layout: their rules are reused (`use rule ... as design_... with:`), with
# the input named `geometry` (see isolator.stages.common.job_section) and outputs under results/design/recommended/.
#
# Included after singularity.smk and timing.smk (the Snakefile's explicit list): it reuses their rules
# and SING_CASES. Nothing heavy is imported here: the shard count is read from the config.

DESIGN = config["design"]
# one shard per outrigger angle: design.theta_deg plus the paper's geometry.theta_deg (isolator.design.design_grid)
DESIGN_SHARDS = list(range(len({float(t) for t in DESIGN["theta_deg"]} | {float(config["geometry"]["theta_deg"])})))
REC = "results/design/recommended"
REC_GEOMETRY = "results/design/recommended.yaml"
REC_SING = dict(SING, geometries=["recommended"])
REC_TIMING = dict(config["timing"], **DESIGN["timing"])
REC_CHUNKS = list(range(REC_TIMING["n_chunks"]))


rule design_sweep:
    output:
        "results/design/sweep_{shard}.csv",
    log:
        "logs/design/sweep_{shard}.log",
    benchmark:
        "logs/benchmarks/design/sweep_{shard}.tsv"
    params:
        geometry=config["geometry"],
        stiffness=config["stiffness"],
        workspace=config["workspace"],
        design=DESIGN,
    threads: 1
    resources:
        mem_mb=1000,
        runtime=10,
    conda:
        CONDA_ENV
    script:
        "../scripts/design_sweep.py"


rule design_study:
    input:
        shards=expand("results/design/sweep_{shard}.csv", shard=DESIGN_SHARDS),
    output:
        sweep="results/design/sweep.csv",
        recommended=REC_GEOMETRY,
        comparison="results/design/comparison.csv",
        conditioning_map="results/design/conditioning_map.csv",
    log:
        "logs/design/study.log",
    benchmark:
        "logs/benchmarks/design/study.tsv"
    params:
        geometry=config["geometry"],
        stiffness=config["stiffness"],
        workspace=config["workspace"],
        design=DESIGN,
    threads: 1
    resources:
        mem_mb=1000,
        runtime=10,
    conda:
        CONDA_ENV
    script:
        "../scripts/design_study.py"


# ---- the paper's singularity stage on the recommended layout ------------------------------------


use rule singularity_polynomials as design_singularity_polynomials with:
    input:
        geometry=REC_GEOMETRY,
    output:
        csv=f"{REC}/singularity/polynomials_{{geometry}}.csv",
        origin=f"{REC}/singularity/origin_values_{{geometry}}.csv",
        json=f"{REC}/singularity/polynomials_{{geometry}}.json",
        texts=expand(f"{REC}/singularity/poly_{{case}}_{{{{geometry}}}}.txt", case=SING_CASES),
    log:
        "logs/design/recommended/polynomials_{geometry}.log",
    benchmark:
        "logs/benchmarks/design/recommended_polynomials_{geometry}.tsv"
    params:
        singularity=REC_SING,
    wildcard_constraints:
        geometry="recommended",
    resources:
        mem_mb=2000,
        runtime=20,


use rule singularity_surface as design_singularity_surface with:
    input:
        geometry=REC_GEOMETRY,
        polynomials=f"{REC}/singularity/polynomials_recommended.json",
    output:
        f"{REC}/singularity/surface_{{sing_case}}.npz",
    log:
        "logs/design/recommended/surface_{sing_case}.log",
    benchmark:
        "logs/benchmarks/design/recommended_surface_{sing_case}.tsv"
    params:
        singularity=REC_SING,
    wildcard_constraints:
        sing_case="fig1[23][a-z]_recommended",


use rule singularity_conditioning as design_singularity_conditioning with:
    input:
        geometry=REC_GEOMETRY,
    output:
        conditioning=f"{REC}/singularity/conditioning.csv",
        exact_dets=f"{REC}/singularity/exact_dets.csv",
        relation=f"{REC}/singularity/relation.json",
    log:
        "logs/design/recommended/conditioning.log",
    benchmark:
        "logs/benchmarks/design/recommended_conditioning.tsv"
    params:
        singularity=REC_SING,


use rule singularity_margins as design_singularity_margins with:
    input:
        geometry=REC_GEOMETRY,
    output:
        f"{REC}/singularity/margins.csv",
    log:
        "logs/design/recommended/margins.log",
    benchmark:
        "logs/benchmarks/design/recommended_margins.tsv"
    params:
        singularity=REC_SING,


use rule fig12 as design_fig12 with:
    input:
        notebook="notebooks/fig12_position_singularity.ipynb",
        surf_a=f"{REC}/singularity/surface_fig12a_recommended.npz",
        surf_b=f"{REC}/singularity/surface_fig12b_recommended.npz",
        surf_c=f"{REC}/singularity/surface_fig12c_recommended.npz",
        surf_d=f"{REC}/singularity/surface_fig12d_recommended.npz",
        polynomials=f"{REC}/singularity/polynomials_recommended.csv",
        conditioning=f"{REC}/singularity/conditioning.csv",
        margins=f"{REC}/singularity/margins.csv",
        registry=config["claims"]["registry"],
    output:
        notebook="results/notebooks/recommended_fig12_position_singularity.ipynb",
        out_png="results/figures/recommended_fig12.png",
        out_svg="results/figures/recommended_fig12.svg",
        cond_png="results/figures/recommended_singularity_conditioning.png",
        cond_svg="results/figures/recommended_singularity_conditioning.svg",
    log:
        "logs/figures/recommended_fig12.log",
    benchmark:
        "logs/benchmarks/figures/recommended_fig12.tsv"


use rule fig13 as design_fig13 with:
    input:
        notebook="notebooks/fig13_orientation_singularity.ipynb",
        surf_a=f"{REC}/singularity/surface_fig13a_recommended.npz",
        surf_b=f"{REC}/singularity/surface_fig13b_recommended.npz",
        surf_c=f"{REC}/singularity/surface_fig13c_recommended.npz",
        surf_d=f"{REC}/singularity/surface_fig13d_recommended.npz",
        origin=f"{REC}/singularity/origin_values_recommended.csv",
    output:
        notebook="results/notebooks/recommended_fig13_orientation_singularity.ipynb",
        out_png="results/figures/recommended_fig13.png",
        out_svg="results/figures/recommended_fig13.svg",
    log:
        "logs/figures/recommended_fig13.log",
    benchmark:
        "logs/benchmarks/figures/recommended_fig13.tsv"


# ---- the paper's timing stage on the recommended layout (sizes of design.timing) -----------------


use rule fk_timing_chunk as design_timing_chunk with:
    input:
        geometry=REC_GEOMETRY,
        registry=config["claims"]["registry"],
    output:
        rows=f"{REC}/timing/chunk_{{i}}.npz",
        info=f"{REC}/timing/chunk_{{i}}.json",
    log:
        "logs/design/recommended/timing_chunk_{i}.log",
    benchmark:
        "logs/benchmarks/design/recommended_timing_chunk_{i}.tsv"
    params:
        n_chunks=REC_TIMING["n_chunks"],
        timing=REC_TIMING,


use rule fk_timing_merge as design_timing_merge with:
    input:
        geometry=REC_GEOMETRY,
        rows=expand(f"{REC}/timing/chunk_{{i}}.npz", i=REC_CHUNKS),
        info=expand(f"{REC}/timing/chunk_{{i}}.json", i=REC_CHUNKS),
        registry=config["claims"]["registry"],
    output:
        study=f"{REC}/timing/fk_study.npz",
        summary=f"{REC}/timing/summary.csv",
        ratios=f"{REC}/timing/ratios.csv",
        paper_case=f"{REC}/timing/paper_case.csv",
        # the F4 verdict on this layout: written by the shared script, not part of the claims ledger
        verdicts=f"{REC}/timing/verdicts.json",
    log:
        "logs/design/recommended/timing_merge.log",
    benchmark:
        "logs/benchmarks/design/recommended_timing_merge.tsv"
    params:
        timing=REC_TIMING,
    resources:
        mem_mb=4000,
        runtime=30,


# ---- the design figure -------------------------------------------------------------------------


rule design_fig:
    input:
        notebook="notebooks/design_study.ipynb",
        sweep="results/design/sweep.csv",
        recommended=REC_GEOMETRY,
        comparison="results/design/comparison.csv",
        conditioning_map="results/design/conditioning_map.csv",
        paper_timing="results/timing/summary.csv",
        recommended_timing=f"{REC}/timing/summary.csv",
        paper_conditioning="results/singularity/conditioning.csv",
        recommended_conditioning=f"{REC}/singularity/conditioning.csv",
    output:
        notebook="results/notebooks/design_study.ipynb",
        design_png="results/figures/design.png",
        design_svg="results/figures/design.svg",
        map_png="results/figures/conditioning_map.png",
        map_svg="results/figures/conditioning_map.svg",
    log:
        "logs/figures/design.log",
    benchmark:
        "logs/benchmarks/figures/design.tsv"
    params:
        parameters=notebook_parameters(
            balance_tolerance=float(DESIGN["balance_tolerance"]),
            paper_theta_deg=float(config["geometry"]["theta_deg"]),
        ),
    conda:
        CONDA_ENV
    script:
        "../scripts/run_notebook.py"


NOTEBOOKS.append("results/notebooks/design_study.ipynb")
FINAL_TARGETS.extend(
    [
        "results/design/sweep.csv",
        REC_GEOMETRY,
        "results/design/comparison.csv",
        "results/design/conditioning_map.csv",
        f"{REC}/timing/summary.csv",
        f"{REC}/timing/paper_case.csv",
        f"{REC}/singularity/polynomials_recommended.csv",
        "results/figures/design.png",
        "results/figures/design.svg",
        "results/figures/conditioning_map.png",
        "results/figures/conditioning_map.svg",
        "results/figures/recommended_fig12.png",
        "results/figures/recommended_fig12.svg",
        "results/figures/recommended_fig13.png",
        "results/figures/recommended_fig13.svg",
        "results/figures/recommended_singularity_conditioning.png",
        "results/figures/recommended_singularity_conditioning.svg",
    ]
)
LOCAL_RULES.extend(["design_study", "design_timing_merge"])
BENCHMARKS.extend(
    expand("logs/benchmarks/design/sweep_{shard}.tsv", shard=DESIGN_SHARDS)
    + ["logs/benchmarks/design/study.tsv"]
    + ["logs/benchmarks/design/recommended_polynomials_recommended.tsv"]
    + expand("logs/benchmarks/design/recommended_surface_{case}_recommended.tsv", case=SING_CASES)
    + [f"logs/benchmarks/design/recommended_{n}.tsv" for n in ("conditioning", "margins", "timing_merge")]
    + expand("logs/benchmarks/design/recommended_timing_chunk_{i}.tsv", i=REC_CHUNKS)
    + [f"logs/benchmarks/figures/{n}.tsv" for n in ("recommended_fig12", "recommended_fig13", "design")]
)
