# Stage: the exact dual-quaternion quadratic system of Sec. 3.3 (Eqs. 25-32) and the printed blocks of Sec. 4.3.
# K5 (the vector C) is decided by the ik stage; this stage writes C into Q.npz and decides M1, K6, K7, K8.


rule model:
    input:
        registry=config["claims"]["registry"],
    output:
        q_comparison=report(
            "results/model/q_comparison.csv", caption="../report/captions/q_comparison.rst", category="Tables", subcategory="Model"
        ),
        block_summary="results/model/q_block_summary.csv",
        npz="results/model/Q.npz",
        structure="results/model/structure.txt",
        verdicts="results/model/verdicts.json",
    log:
        "logs/model/model.log",
    benchmark:
        "logs/benchmarks/model/model.tsv"
    params:
        geometry=config["geometry"],
        test_pose=pose_param("test_pose"),
        claim_ids=["M1", "K6", "K7", "K8"],
    conda:
        CONDA_ENV
    script:
        "../scripts/model_stage.py"


FINAL_TARGETS.extend(
    [
        "results/model/q_comparison.csv",
        "results/model/q_block_summary.csv",
        "results/model/Q.npz",
        "results/model/structure.txt",
    ]
)
VERDICT_FILES.append("results/model/verdicts.json")
BENCHMARKS.append("logs/benchmarks/model/model.tsv")
