"""Snakemake entry point: sample one locus on a 3-D grid and extract its zero set (marching cubes)."""

import numpy as np

from isolator.io import job_logger
from isolator.stages import singularity
from isolator.stages.common import job_section

sm = snakemake  # noqa: F821  (injected by Snakemake)
case = sm.wildcards.sing_case
log = job_logger(sm.log[0], f"singularity_surface_{case}")
res = singularity.run_surface(sm.params.singularity, job_section(sm, "geometry"), case, sm.input.polynomials)
np.savez_compressed(sm.output[0], **{k: (np.asarray(v) if not isinstance(v, str) else np.array(v)) for k, v in res.items()})
log.info("%s: %s, %d vertices, %d faces, check %.2e, %.3g points/s", case, res["status"], len(res["vertices"]),
         len(res["faces"]), res["check_max_rel_error"], res["points_per_second"])
