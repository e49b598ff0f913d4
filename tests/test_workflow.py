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
def test_quick_run_end_to_end(quick_run):
    """The whole quick workflow: every claim in the ledger, the first stages decided, figures and logs."""
    with open(quick_run / "config" / "claims.yaml", encoding="utf-8") as fh:
        ids = [c["id"] for c in yaml.safe_load(fh)["claims"]]
    with open(quick_run / "results" / "claims" / "claims.csv", encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    assert [r["id"] for r in rows] == ids
    decided = {r["id"]: r for r in rows}
    for r in rows:
        assert r["verdict"] in {"reproduced", "not_reproduced", "inconclusive"}, r["id"]
        assert r["reproduced_value"] and r["evidence"]
    assert decided["K2"]["verdict"] == "reproduced"  # IK lengths agree with the printed ones
    assert decided["S1"]["verdict"] == "reproduced"
    html = (quick_run / "results" / "report" / "index.html").read_text(encoding="utf-8")
    assert "Fig. 6" in html
    assert "A better-conditioned layout" in html  # the design study's section (issue 9)
    for fig in ("fig06", "fig09", "fig10", "fig11", "fig12", "fig13", "timing", "design", "conditioning_map",
                "recommended_fig12", "recommended_fig13"):
        for ext in ("png", "svg"):
            assert (quick_run / "results" / "figures" / f"{fig}.{ext}").stat().st_size > 0, (fig, ext)
    # logs mirror the outputs
    assert (quick_run / "logs" / "stiffness" / "stiffness.log").exists()


def test_dry_run_with_a_custom_geometry_file(workflow_copy):
    """A designer's geometry file as a further config file: every stage plans on it, and its name may be
    listed among the singularity geometries (its surfaces drawn in Figs. 12-13)."""
    from isolator.geometry import layout_family

    geometry = layout_family(100, 77, 225, 9, 34, 20, 40).as_config()
    geometry["name"] = "mine"
    overlay = {"geometry": geometry, "singularity": {"geometries": ["paper_table", "mine"], "surface_geometries": ["mine"]}}
    (workflow_copy / "mine.yaml").write_text(yaml.safe_dump(overlay), encoding="utf-8")
    proc = run_snakemake(workflow_copy, "-n", "--configfile", "config/quick.yaml", "mine.yaml")
    assert proc.returncode == 0, proc.stderr[-2000:]
    out = proc.stdout + proc.stderr
    assert "results/singularity/surface_fig12a_mine.npz" in out
    assert "results/singularity/polynomials_mine.json" in out
    assert "rule design_study:" in out
    # an unknown name is a one-line config error before any job
    overlay["singularity"]["geometries"] = ["paper_table", "yours"]
    (workflow_copy / "mine.yaml").write_text(yaml.safe_dump(overlay), encoding="utf-8")
    proc = run_snakemake(workflow_copy, "-n", "--configfile", "config/quick.yaml", "mine.yaml")
    assert proc.returncode == 1
    assert "config error: singularity.geometries: 'yours'" in proc.stderr
