"""Snakemake entry point of the model stage (Sec. 3.3, Eqs. 25-32): see :mod:`isolator.stages.model`."""

from pathlib import Path

import numpy as np

from isolator.io import atomic_write_text, job_logger, write_csv
from isolator.ledger import load_registry, write_verdicts
from isolator.stages import model

sm = snakemake  # noqa: F821  (injected by Snakemake)
log = job_logger(sm.log[0], "model")
registry = load_registry(sm.input.registry)
out = model.run(sm.params.geometry, registry, sm.params.test_pose, sm.params.claim_ids, sm.output.q_comparison)
write_csv(sm.output.q_comparison, out["q_comparison"])
write_csv(sm.output.block_summary, out["block_summary"])
Path(sm.output.npz).parent.mkdir(parents=True, exist_ok=True)
np.savez(sm.output.npz, **out["npz"])
log.info("max |f(x_true)| at the test pose: %.3e", out["max_abs_f"])
atomic_write_text(sm.output.structure, out["structure"])
write_verdicts(sm.output.verdicts, out["verdicts"])
for v in out["verdicts"]:
    log.info("%s: %s", v.id, v.verdict)
