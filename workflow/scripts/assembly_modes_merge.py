"""Snakemake entry point of the assembly_modes merge: summaries and the paper's test case on each layout."""

import pandas as pd

from isolator.config import read_yaml
from isolator.io import job_logger, write_csv
from isolator.stages import assembly_modes

sm = snakemake  # noqa: F821  (injected by Snakemake)
log = job_logger(sm.log[0], "assembly_modes_merge")
p = sm.params
poses = pd.concat([pd.read_csv(f) for f in sm.input.poses], ignore_index=True)
answers = pd.concat([pd.read_csv(f) for f in sm.input.answers], ignore_index=True)
geometries = dict(p.geometries)
if sm.input.recommended:
    geometries["recommended"] = read_yaml(sm.input.recommended)["geometry"]
summary, shares, case = assembly_modes.run_merge(
    poses, answers, geometries, p.test_pose, p.initial_guess, p.methods, p.tolerance, p.max_iter
)  # fmt: skip
for key, table in (
    ("poses", poses),
    ("answers", answers),
    ("summary", summary),
    ("shares", shares),
    ("paper_case", case),
):
    write_csv(getattr(sm.output, key), table)
log.info("%d poses, %d answers on %d layouts", len(poses), len(answers), len(geometries))
