"""Snakemake entry point of the IK verification stage (Sec. 4.3, Eqs. 17, 20, 21, 27, 46)."""

from isolator.io import job_logger, write_json
from isolator.ledger import load_registry, write_verdicts
from isolator.stages import ik

sm = snakemake  # noqa: F821  (injected by Snakemake)
log = job_logger(sm.log[0], "ik_verification")
record, verdicts = ik.run(
    sm.params.geometry, sm.params.test_pose, sm.params.initial_guess, load_registry(sm.input.registry)
)
write_json(sm.output.test_pose, record)
write_verdicts(sm.output.verdicts, verdicts)
for v in verdicts:
    log.info("%s: %s", v.id, v.verdict)
