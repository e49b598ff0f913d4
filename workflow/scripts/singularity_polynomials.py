"""Snakemake entry point: exact locus polynomials of one geometry (Sec. 5, Eqs. 47-50); see isolator.stages.singularity."""

import json
from pathlib import Path

from isolator.io import atomic_write_text, job_logger, write_csv, write_json
from isolator.stages import singularity
from isolator.stages.common import job_section

sm = snakemake  # noqa: F821  (injected by Snakemake)
log = job_logger(sm.log[0], "singularity_polynomials")
out = singularity.run_polynomials(sm.params.singularity, job_section(sm, "geometry"), sm.wildcards.geometry)
write_csv(sm.output.csv, out["rows"])
write_csv(sm.output.origin, out["origin"])
write_json(sm.output.json, {"polynomials": out["json"], "certificates": out["certificates"]})
for path in sm.output.texts:
    atomic_write_text(path, out["text"][Path(path).stem.removeprefix("poly_")])
for r in out["rows"].itertuples():
    log.info("%s/%s: degree %s, %s terms, zero=%s, relation=%s (%s, %.2f s)", r.case, r.geometry, r.degree, r.terms,
             r.identically_zero, r.det_relation_verified, r.route, r.seconds)
log.info("certificates %s", json.dumps(out["certificates"]))
