# Stage: singularity analysis of Sec. 5 (Eqs. 47-50, Figs. 12-13), decided in exact arithmetic.
# Exact locus polynomials per geometry -> polynomials.csv; sampled zero sets per case (wildcard);
# conditioning of the line Jacobian; margins to the singular set; verdicts J1, Y1-Y5.

import json
import re

SING = config["singularity"]
SING_CASES = [f"fig12{k}" for k in SING["fig12_orientations"]] + [f"fig13{k}" for k in SING["fig13_positions"]]
SING_SURFACES = [f"{c}_{g}" for g in SING["surface_geometries"] for c in SING_CASES]


# geometry names: the paper's variants, the control design, and a custom geometry of the config by its name
SING_GEOMETRY_NAMES = ["paper_table", "paper_formula", "control"] + (
    [config["geometry"].get("name", "custom")] if config["geometry"]["variant"] == "custom" else []
)
SING_GEOMETRY_RE = "|".join(re.escape(n) for n in SING_GEOMETRY_NAMES)


wildcard_constraints:
    geometry=SING_GEOMETRY_RE,
    sing_case=f"fig1[23][a-z]_({SING_GEOMETRY_RE})",


rule singularity_polynomials:
    output:
        csv="results/singularity/polynomials_{geometry}.csv",
        origin="results/singularity/origin_values_{geometry}.csv",
        json="results/singularity/polynomials_{geometry}.json",
        texts=expand("results/singularity/poly_{case}_{{geometry}}.txt", case=SING_CASES),
    log:
        "logs/singularity/polynomials_{geometry}.log",
    benchmark:
        "logs/benchmarks/singularity/polynomials_{geometry}.tsv"
    params:
        singularity=SING,
        geometry=config["geometry"],
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    conda:
        CONDA_ENV
    script:
        "../scripts/singularity_polynomials.py"


rule singularity_tables:
    input:
        csv=expand("results/singularity/polynomials_{geometry}.csv", geometry=SING["geometries"]),
        origin=expand("results/singularity/origin_values_{geometry}.csv", geometry=SING["geometries"]),
    output:
        csv="results/singularity/polynomials.csv",
        origin="results/singularity/origin_values.csv",
    log:
        "logs/singularity/tables.log",
    benchmark:
        "logs/benchmarks/singularity/tables.tsv"
    conda:
        CONDA_ENV
    script:
        "../scripts/singularity_tables.py"


rule singularity_surface:
    input:
        polynomials=lambda wc: f"results/singularity/polynomials_{wc.sing_case.split('_', 1)[1]}.json",
    output:
        "results/singularity/surface_{sing_case}.npz",
    log:
        "logs/singularity/surface_{sing_case}.log",
    benchmark:
        "logs/benchmarks/singularity/surface_{sing_case}.tsv"
    params:
        singularity=SING,
        geometry=config["geometry"],
    threads: 2
    resources:
        mem_mb=2000,
        runtime=10,
    conda:
        CONDA_ENV
    script:
        "../scripts/singularity_surface.py"


rule singularity_conditioning:
    output:
        conditioning="results/singularity/conditioning.csv",
        exact_dets="results/singularity/exact_dets.csv",
        relation="results/singularity/relation.json",
    log:
        "logs/singularity/conditioning.log",
    benchmark:
        "logs/benchmarks/singularity/conditioning.tsv"
    params:
        singularity=SING,
        geometry=config["geometry"],
        test_pose=pose_param("test_pose"),
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    conda:
        CONDA_ENV
    script:
        "../scripts/singularity_conditioning.py"


rule singularity_margins:
    output:
        "results/singularity/margins.csv",
    log:
        "logs/singularity/margins.log",
    benchmark:
        "logs/benchmarks/singularity/margins.tsv"
    params:
        singularity=SING,
        geometry=config["geometry"],
        test_pose=pose_param("test_pose"),
        initial_guess=pose_param("initial_guess"),
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    conda:
        CONDA_ENV
    script:
        "../scripts/singularity_margins.py"


rule singularity_verdicts:
    input:
        registry=config["claims"]["registry"],
        polynomials="results/singularity/polynomials.csv",
        origin="results/singularity/origin_values.csv",
        conditioning="results/singularity/conditioning.csv",
        exact_dets="results/singularity/exact_dets.csv",
        relation="results/singularity/relation.json",
        margins="results/singularity/margins.csv",
    output:
        "results/singularity/verdicts.json",
    log:
        "logs/singularity/verdicts.log",
    benchmark:
        "logs/benchmarks/singularity/verdicts.tsv"
    conda:
        CONDA_ENV
    script:
        "../scripts/singularity_verdicts.py"


SING_FIG_GEOMETRY = SING["surface_geometries"][0] if SING["surface_geometries"] else "paper_table"


rule fig12:
    input:
        notebook="notebooks/fig12_position_singularity.ipynb",
        surf_a=f"results/singularity/surface_fig12a_{SING_FIG_GEOMETRY}.npz",
        surf_b=f"results/singularity/surface_fig12b_{SING_FIG_GEOMETRY}.npz",
        surf_c=f"results/singularity/surface_fig12c_{SING_FIG_GEOMETRY}.npz",
        surf_d=f"results/singularity/surface_fig12d_{SING_FIG_GEOMETRY}.npz",
        polynomials="results/singularity/polynomials.csv",
        conditioning="results/singularity/conditioning.csv",
        margins="results/singularity/margins.csv",
        registry=config["claims"]["registry"],
    output:
        notebook="results/notebooks/fig12_position_singularity.ipynb",
        out_png="results/figures/fig12.png",
        out_svg="results/figures/fig12.svg",
        cond_png="results/figures/singularity_conditioning.png",
        cond_svg="results/figures/singularity_conditioning.svg",
    log:
        "logs/figures/fig12.log",
    benchmark:
        "logs/benchmarks/figures/fig12.tsv"
    params:
        parameters=notebook_parameters(
            workspace_mm=float(SING["conditioning"]["workspace_mm"]),
            orientations=json.dumps(SING["fig12_orientations"]),
        ),
    conda:
        CONDA_ENV
    script:
        "../scripts/run_notebook.py"


rule fig13:
    input:
        notebook="notebooks/fig13_orientation_singularity.ipynb",
        surf_a=f"results/singularity/surface_fig13a_{SING_FIG_GEOMETRY}.npz",
        surf_b=f"results/singularity/surface_fig13b_{SING_FIG_GEOMETRY}.npz",
        surf_c=f"results/singularity/surface_fig13c_{SING_FIG_GEOMETRY}.npz",
        surf_d=f"results/singularity/surface_fig13d_{SING_FIG_GEOMETRY}.npz",
        origin="results/singularity/origin_values.csv",
    output:
        notebook="results/notebooks/fig13_orientation_singularity.ipynb",
        out_png="results/figures/fig13.png",
        out_svg="results/figures/fig13.svg",
    log:
        "logs/figures/fig13.log",
    benchmark:
        "logs/benchmarks/figures/fig13.tsv"
    params:
        parameters=notebook_parameters(workspace_deg=float(SING["conditioning"]["workspace_deg"])),
    conda:
        CONDA_ENV
    script:
        "../scripts/run_notebook.py"


NOTEBOOKS.append("results/notebooks/fig12_position_singularity.ipynb")
NOTEBOOKS.append("results/notebooks/fig13_orientation_singularity.ipynb")
FINAL_TARGETS.extend(
    [
        "results/figures/fig12.png",
        "results/figures/fig12.svg",
        "results/figures/fig13.png",
        "results/figures/fig13.svg",
        "results/figures/singularity_conditioning.png",
        "results/figures/singularity_conditioning.svg",
    ]
)
FINAL_TARGETS.extend(
    [
        "results/singularity/polynomials.csv",
        "results/singularity/origin_values.csv",
        "results/singularity/conditioning.csv",
        "results/singularity/exact_dets.csv",
        "results/singularity/relation.json",
        "results/singularity/margins.csv",
    ]
    + expand("results/singularity/surface_{sing_case}.npz", sing_case=SING_SURFACES)
    + expand("results/singularity/poly_{case}_{geometry}.txt", case=SING_CASES, geometry=SING["geometries"])
)
VERDICT_FILES.append("results/singularity/verdicts.json")
LOCAL_RULES.append("singularity_tables")
BENCHMARKS.extend(
    expand("logs/benchmarks/singularity/polynomials_{geometry}.tsv", geometry=SING["geometries"])
    + expand("logs/benchmarks/singularity/surface_{sing_case}.tsv", sing_case=SING_SURFACES)
    + [f"logs/benchmarks/singularity/{n}.tsv" for n in ("tables", "conditioning", "margins", "verdicts")]
    + ["logs/benchmarks/figures/fig12.tsv", "logs/benchmarks/figures/fig13.tsv"]
)
