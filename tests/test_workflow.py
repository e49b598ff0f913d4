"""The workflow end to end: dry run of the default config, and the first stages + report in a scratch copy."""

from __future__ import annotations

import csv

import pytest
import yaml

from .conftest import run_snakemake


def test_dry_run_default_config(workflow_copy):
    proc = run_snakemake(workflow_copy, "-n")
    assert proc.returncode == 0, proc.stderr[-2000:]
    for rule in ("stiffness", "ik_verification", "claims", "report"):
        assert f"rule {rule}:" in proc.stdout or f"rule {rule}:" in proc.stderr


@pytest.mark.slow
def test_first_stages_and_report_end_to_end(workflow_copy):
    proc = run_snakemake(workflow_copy, "results/claims/claims.csv", "results/report/index.html")
    assert proc.returncode == 0, proc.stderr[-3000:]
    with open(workflow_copy / "config" / "claims.yaml", encoding="utf-8") as fh:
        ids = [c["id"] for c in yaml.safe_load(fh)["claims"]]
    with open(workflow_copy / "results" / "claims" / "claims.csv", encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    assert [r["id"] for r in rows] == ids
    decided = {r["id"]: r for r in rows if r["verdict"] != "pending"}
    for cid in ("S1", "S2", "S3", "S4", "S5", "G1", "K1", "K2", "K3", "K4", "K5", "K9"):
        r = decided[cid]
        assert r["verdict"] in {"reproduced", "not_reproduced", "inconclusive"}
        assert r["reproduced_value"] and r["evidence"]
    assert decided["K2"]["verdict"] == "reproduced"  # IK lengths agree with the printed ones
    assert decided["S1"]["verdict"] == "reproduced"
    html = (workflow_copy / "results" / "report" / "index.html").read_text(encoding="utf-8")
    assert "fig06" in html.lower() or "Fig. 6" in html
    for ext in ("png", "svg"):
        assert (workflow_copy / "results" / "figures" / f"fig06.{ext}").stat().st_size > 0
    # logs mirror the outputs
    assert (workflow_copy / "logs" / "stiffness" / "stiffness.log").exists()
    # a second run has nothing to do
    again = run_snakemake(workflow_copy, "-n", "results/claims/claims.csv", "results/report/index.html")
    assert "Nothing to be done" in again.stdout + again.stderr
