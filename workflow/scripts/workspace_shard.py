"""Snakemake entry point of one workspace shard (geometry x kind): volumes, capability, grids (issue 17)."""

import numpy as np

from isolator.io import job_logger, write_csv
from isolator.stages import workspace
from isolator.stages.common import job_section

sm = snakemake  # noqa: F821  (injected by Snakemake)
log = job_logger(sm.log[0], "workspace_shard")
p = sm.params
# geometry and workspace (stroke): the config's, or those of the input geometry file (the recommended layout)
rows, arrays = workspace.run(
    sm.wildcards.ws_kind,
    sm.wildcards.ws_geometry,
    job_section(sm, "geometry"),
    job_section(sm, "workspace"),
    p.reach,
    p.test_pose,
    p.initial_guess,
)
write_csv(sm.output.rows, rows)
np.savez_compressed(sm.output.arrays, **arrays)
log.info(
    "%s %s: %s",
    sm.wildcards.ws_geometry,
    sm.wildcards.ws_kind,
    rows[["case", "volume_mm3", "volume_deg3", "capability_deg", "singular_free_share"]].to_dict("records"),
)
