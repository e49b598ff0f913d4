"""Snakemake entry point: sample one locus on a 3-D grid and extract its zero set (marching cubes)."""

import json

import numpy as np

from isolator.io import job_logger
from isolator.singularity import numeric_geometries, sample_surface
from isolator.stages.common import job_section

sm = snakemake  # noqa: F821  (injected by Snakemake)
log = job_logger(sm.log[0], f"singularity_surface_{sm.wildcards.sing_case}")
geometry_cfg = job_section(sm, "geometry")  # the config's, or the input geometry file's
cfg = sm.params.singularity
case, geometry = sm.wildcards.sing_case.split("_", 1)
with open(sm.input.polynomials, encoding="utf-8") as fh:
    poly = json.load(fh)["polynomials"][sm.wildcards.sing_case]
g = {x.name: x for x in numeric_geometries(dict(cfg, geometries=[geometry]), geometry_cfg)}[geometry]
if poly["kind"] == "position":
    box, mode = cfg["position_box_mm"], "position"
else:
    w = float(cfg["orientation_box_deg"])
    box, mode = {"x": [-w, w], "y": [-w, w], "z": [-w, w]}, "rotvec_deg"
res = sample_surface(poly, g, box, int(cfg["grid_resolution"]), mode, int(cfg["check_points"]), int(cfg["seed"]))
if np.isfinite(res["check_max_rel_error"]) and res["check_max_rel_error"] > 1e-6:
    raise RuntimeError(f"{sm.wildcards.sing_case}: grid evaluator disagrees with direct determinants ({res['check_max_rel_error']:.2e})")
np.savez_compressed(sm.output[0], **{k: (np.asarray(v) if not isinstance(v, str) else np.array(v)) for k, v in res.items()})
log.info("%s: %s, %d vertices, %d faces, check %.2e, %.3g points/s", sm.wildcards.sing_case, res["status"], len(res["vertices"]),
         len(res["faces"]), res["check_max_rel_error"], res["points_per_second"])
