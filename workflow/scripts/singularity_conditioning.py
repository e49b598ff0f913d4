"""Snakemake entry point: conditioning of the line Jacobian, exact determinants at random poses,
and the numeric check of det J_x^q = 2^13 det J_line."""

import pandas as pd

from isolator.io import job_logger, write_csv, write_json
from isolator.singularity import (
    conditioning_table,
    exact_geometry,
    exact_random_determinants,
    geometry_spec,
    numeric_geometries,
    relation_check,
)
from isolator.stages.common import job_section

sm = snakemake  # noqa: F821  (injected by Snakemake)
log = job_logger(sm.log[0], "singularity_conditioning")
geometry_cfg = job_section(sm, "geometry")  # the config's, or the input geometry file's
cfg, c = sm.params.singularity, sm.params.singularity["conditioning"]
geoms = numeric_geometries(cfg, geometry_cfg)
cond = conditioning_table(geoms, sm.params.test_pose, int(c["samples"]), float(c["workspace_mm"]), float(c["workspace_deg"]),
                          int(c["path_points"]), c["deltas_mm"], int(cfg["seed"]))
write_csv(sm.output.conditioning, cond)
dets = []
for name in cfg["geometries"]:
    spec = geometry_spec(name, geometry_cfg)
    eg = exact_geometry(spec, control=cfg["control"])
    dets.append(exact_random_determinants(eg, int(c["exact_samples"]), int(cfg["seed"]), float(c["workspace_mm"])))
write_csv(sm.output.exact_dets, pd.concat(dets, ignore_index=True))
rel = relation_check(geoms, int(cfg["relation_poses"]), int(cfg["seed"]))
write_json(sm.output.relation, rel)
log.info("relation max rel error %.2e; nominal cond %s", rel["max_rel_error"],
         cond[cond.analysis == "nominal"][["geometry", "cond"]].to_dict("records"))
