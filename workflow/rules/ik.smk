# Stage: inverse-kinematics verification at the test pose of Sec. 4.3 (Eqs. 17, 20, 24, 27, 46).


rule ik_verification:
    input:
        registry=config["claims"]["registry"],
    output:
        test_pose="results/ik/test_pose.json",
        verdicts="results/ik/verdicts.json",
    log:
        "logs/ik/ik_verification.log",
    benchmark:
        "logs/benchmarks/ik/ik_verification.tsv"
    params:
        geometry=config["geometry"],
        test_pose=pose_param("test_pose"),
        initial_guess=pose_param("initial_guess"),
    conda:
        CONDA_ENV
    script:
        "../scripts/ik_verification.py"


FINAL_TARGETS.append("results/ik/test_pose.json")
VERDICT_FILES.append("results/ik/verdicts.json")
BENCHMARKS.append("logs/benchmarks/ik/ik_verification.tsv")
