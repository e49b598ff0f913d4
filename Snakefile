# Reproduction of Zheng et al. (2023), Symmetry 15, 562. Run with `make reproduce`.
# Thin on purpose: configuration and its validation, the stage rule files, the default target.

configfile: "config/config.yaml"


include: "workflow/rules/common.smk"


for _rules in STAGE_RULE_FILES:

    include: _rules


rule all:
    default_target: True
    input:
        FINAL_TARGETS,
        "results/claims/claims.csv",
        "results/report/index.html",


# Plotting, merging, the ledger and the report run on the submitting host under a cluster executor;
# the computing stages become cluster jobs (see LOCAL_RULES in workflow/rules/common.smk).
workflow.localrules(*local_rule_names(workflow.rules))
