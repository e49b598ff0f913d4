# Reproduction of Zheng et al. (2023), Symmetry 15, 562. Run with `make reproduce`.
# Thin on purpose: configuration and its validation, the stage rule files in order, the default target.

configfile: "config/config.yaml"


include: "workflow/rules/common.smk"
# One file per stage, each with its figure rule; the design study reuses the singularity and timing
# rules (`use rule`), so it comes after them; the ledger and the report read every stage's outputs.
include: "workflow/rules/stiffness.smk"
include: "workflow/rules/ik.smk"
include: "workflow/rules/model.smk"
include: "workflow/rules/fk.smk"
include: "workflow/rules/timing.smk"
include: "workflow/rules/singularity.smk"
include: "workflow/rules/design.smk"
include: "workflow/rules/workspace.smk"
include: "workflow/rules/assembly_modes.smk"
include: "workflow/rules/claims.smk"
include: "workflow/rules/report.smk"


rule all:
    default_target: True
    input:
        FINAL_TARGETS,
        "results/claims/claims.csv",
        "results/report/index.html",


# Plotting, merging, the ledger and the report run on the submitting host under a cluster executor;
# the computing stages become cluster jobs (see LOCAL_RULES in workflow/rules/common.smk).
workflow.localrules(*local_rule_names(workflow.rules))
