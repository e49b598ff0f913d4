"""Snakemake entry point of the design_study merge: sweep table, recommended layout (a config overlay),
the side-by-side comparison with the paper's layout and the conditioning maps of both."""

from isolator.io import atomic_write_text, job_logger, write_csv
from isolator.stages import design

sm = snakemake  # noqa: F821  (injected by Snakemake)
log = job_logger(sm.log[0], "design_study")
p = sm.params
out = design.run_study(sm.input.shards, p.geometry, p.stiffness, p.workspace, p.design)
write_csv(sm.output.sweep, out["sweep"])
atomic_write_text(sm.output.recommended, out["recommended_yaml"])
write_csv(sm.output.comparison, out["comparison"])
write_csv(sm.output.conditioning_map, out["conditioning_map"])
sweep, best = out["sweep"], out["best"]
if out["edges"]:
    log.warning("recommended layout on the edge of the swept grid in %s", ", ".join(out["edges"]))
log.info("%d layouts, %d candidates; recommended theta %g alpha %g beta %g (min inverse condition %.4g, balance %.4g)",
         len(sweep), int(sweep.candidate.sum()), best.theta_deg, best.alpha_deg, best.beta_deg,
         best.inverse_condition_min, best.K_balance)
