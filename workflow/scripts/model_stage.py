"""Snakemake entry point of the model stage: the exact quadratic system of Sec. 3.3 (Eqs. 25-32).

Writes the entry-by-entry comparison of the Sec. 4.3 blocks with the derived Hessians, the
numeric (Q, C) at the test pose, the exact symbolic structure comparison of Eqs. 28-30, and the
verdicts of this stage.
"""

from pathlib import Path

import numpy as np
import pandas as pd

from isolator.geometry import load_geometry
from isolator.io import atomic_write_text, job_logger, write_csv
from isolator.ledger import load_registry, write_verdicts
from isolator.model import (
    READINGS,
    X_ORDER,
    block_match_summary,
    constant_vector,
    model_verdicts,
    q_comparison_rows,
    quadratic_system,
    structure_comparison,
)

sm = snakemake  # noqa: F821  (injected by Snakemake)
log = job_logger(sm.log[0], "model")
registry = load_registry(sm.input.registry)
geometry = load_geometry(sm.params.geometry)
pose = sm.params.test_pose

rows = []
for variant in (geometry, load_geometry("paper_formula")):
    rows += q_comparison_rows(variant, registry)
write_csv(sm.output.q_comparison, pd.DataFrame(rows))

summary = []
for variant in (geometry, load_geometry("paper_formula")):
    summary += block_match_summary(variant, registry)
write_csv(sm.output.block_summary, pd.DataFrame(summary))

res = constant_vector(geometry, pose["P"], pose["euler_deg"])
Q, C = quadratic_system(geometry, res["lengths"])
Path(sm.output.npz).parent.mkdir(parents=True, exist_ok=True)
np.savez(
    sm.output.npz,
    Q=Q,
    C=C,
    x_order=np.array(X_ORDER),
    lengths=res["lengths"],
    x_test_pose=res["x"],
    f_at_test_pose=res["f_at_x"],
)
log.info("max |f(x_true)| at the test pose: %.3e", float(np.max(np.abs(res["f_at_x"]))))

sc = structure_comparison()
lines = ["# Eqs. 28-30 as printed vs the exact Hessian (symbolic a_i, b_i); x = (q_r, q_d) derived order"]
lines += [f"{k}: {v}" for k, v in sc["summary"].items()]
lines += ["", "# readings"] + [f"{k}: {v}" for k, v in READINGS.items() if k in ("stated_x", "swapped_x")]
lines += ["", "reading\tblock\trow\tcol\tmatch\tprinted\tderived\tdifference"]
lines += [
    f"{e['reading']}\t{e['block']}\t{e['row']}\t{e['col']}\t{e['match']}\t{e['printed']}\t{e['derived']}\t"
    f"{e['difference']}"
    for e in sc["entries"]
]
atomic_write_text(sm.output.structure, "\n".join(lines) + "\n")

verdicts = model_verdicts(
    registry,
    pose["P"],
    pose["euler_deg"],
    geometry,
    artefact=sm.output.q_comparison,
    claim_ids=sm.params.claim_ids,
)
write_verdicts(sm.output.verdicts, verdicts)
for v in verdicts:
    log.info("%s: %s", v.id, v.verdict)
