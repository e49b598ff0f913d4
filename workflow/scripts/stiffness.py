"""Snakemake entry point of the stiffness stage (Sec. 4.1, Eqs. 41-45; Fig. 6 data)."""

from isolator.io import job_logger, write_csv
from isolator.ledger import load_registry, write_verdicts
from isolator.stages import stiffness

sm = snakemake  # noqa: F821  (injected by Snakemake)
log = job_logger(sm.log[0], "stiffness")
sizing, curve, verdicts = stiffness.run(sm.params.geometry, sm.params.stiffness, load_registry(sm.input.registry))
write_csv(sm.output.sizing, sizing)
write_csv(sm.output.ratio_curve, curve)
write_verdicts(sm.output.verdicts, verdicts)
for v in verdicts:
    log.info("%s: %s", v.id, v.verdict)
