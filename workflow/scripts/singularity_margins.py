"""Snakemake entry point: distances from the nominal pose to the singular set versus orientation (Y3)."""

from isolator.io import job_logger, write_csv
from isolator.singularity import margins_table, numeric_geometries
from isolator.stages.common import job_section

sm = snakemake  # noqa: F821  (injected by Snakemake)
log = job_logger(sm.log[0], "singularity_margins")
geometry_cfg = job_section(sm, "geometry")  # the config's, or the input geometry file's
cfg, m = sm.params.singularity, sm.params.singularity["margins"]
geoms = numeric_geometries(cfg, geometry_cfg)
dirs = {"test_orientation": sm.params.test_pose["euler_deg"], "initial_guess": sm.params.initial_guess["euler_deg"]}
tab = margins_table(geoms, dirs, m["magnitudes_deg"], int(m["directions"]), float(m["position_max_mm"]), float(m["rotation_max_deg"]))
write_csv(sm.output[0], tab)
log.info("%d margin rows", len(tab))
