"""Snakemake entry point: conditioning of the line Jacobian, exact determinants at random poses,
and the numeric check of det J_x^q = 2^13 det J_leg."""

from isolator.io import job_logger, write_csv, write_json
from isolator.stages import singularity
from isolator.stages.common import job_section

sm = snakemake  # noqa: F821  (injected by Snakemake)
log = job_logger(sm.log[0], "singularity_conditioning")
out = singularity.run_conditioning(sm.params.singularity, job_section(sm, "geometry"), sm.params.test_pose)
write_csv(sm.output.conditioning, out["conditioning"])
write_csv(sm.output.exact_dets, out["exact_dets"])
write_json(sm.output.relation, out["relation"])
cond = out["conditioning"]
log.info("relation max rel error %.2e; nominal cond %s", out["relation"]["max_rel_error"],
         cond[cond.analysis == "nominal"][["geometry", "cond"]].to_dict("records"))
