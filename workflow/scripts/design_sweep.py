"""Snakemake entry point of one design_study shard: every (alpha, beta) layout at one outrigger angle."""

from isolator.design import design_grid, sweep_layouts, workspace_sample
from isolator.io import job_logger, write_csv
from isolator.stiffness import outrigger_stiffness

sm = snakemake  # noqa: F821  (injected by Snakemake)
log = job_logger(sm.log[0], "design_sweep")
geometry, design = sm.params.geometry, sm.params.design
alphas, betas, thetas = design_grid(design, geometry["theta_deg"])
theta = thetas[int(sm.wildcards.shard)]
P, R = workspace_sample(sm.params.workspace, int(design["workspace_samples"]), int(design["seed"]))
k_d = outrigger_stiffness(float(sm.params.stiffness["k_s"]), float(sm.params.stiffness["k_m"]))
rows = sweep_layouts(geometry, k_d, alphas, betas, theta, P, R, float(design["min_joint_spacing_mm"]),
                     float(design["balance_tolerance"]), design["max_outrigger_misalignment_deg"], float(geometry["theta_deg"]))
write_csv(sm.output[0], rows)
log.info("theta %.3g deg: %d layouts, %d feasible, %d balanced, %d candidates", theta, len(rows), int(rows.feasible.sum()),
         int(rows.balanced.sum()), int(rows.candidate.sum()))
