"""Tests of isolator.stages.singularity: the rule entry points on a small configuration, end to end."""

from __future__ import annotations

import copy

import numpy as np
import pandas as pd
import pytest
import yaml

from isolator.io import write_csv, write_json
from isolator.ledger import load_registry
from isolator.stages import singularity

from ..conftest import ROOT


@pytest.fixture(scope="module")
def cfg():
    full = yaml.safe_load((ROOT / "config" / "config.yaml").read_text(encoding="utf-8"))
    s = copy.deepcopy(full["singularity"])
    s.update(geometries=["paper_table"], fig12_orientations={"a": [0, 0, 0], "b": [8, -5, 10]},
             fig13_positions={"b": [5, 15, 100]}, grid_resolution=12, check_points=20, relation_poses=20)
    s["conditioning"].update(samples=20, exact_samples=2, path_points=5, deltas_mm=[1e-3])
    s["margins"].update(magnitudes_deg=[0, 5], directions=12)
    return {"singularity": s, "geometry": full["geometry"], "poses": full["poses"], "registry": full["claims"]["registry"]}


@pytest.fixture(scope="module")
def stage_dir(cfg, tmp_path_factory):
    """The stage's tables written as the rules write them (small sizes)."""
    d = tmp_path_factory.mktemp("singularity")
    s, g, poses = cfg["singularity"], cfg["geometry"], cfg["poses"]
    out = singularity.run_polynomials(s, g, "paper_table")
    write_csv(d / "polynomials_paper_table.csv", out["rows"])
    write_csv(d / "origin_values_paper_table.csv", out["origin"])
    write_json(d / "polynomials_paper_table.json", {"polynomials": out["json"], "certificates": out["certificates"]})
    polys, origin = singularity.run_tables([d / "polynomials_paper_table.csv"], [d / "origin_values_paper_table.csv"])
    write_csv(d / "polynomials.csv", polys)
    write_csv(d / "origin_values.csv", origin)
    cond = singularity.run_conditioning(s, g, poses["test_pose"])
    write_csv(d / "conditioning.csv", cond["conditioning"])
    write_csv(d / "exact_dets.csv", cond["exact_dets"])
    write_json(d / "relation.json", cond["relation"])
    write_csv(d / "margins.csv", singularity.run_margins(s, g, poses["test_pose"], poses["initial_guess"]))
    return d, out


def test_polynomials_of_the_table(stage_dir):
    _, out = stage_dir
    rows = out["rows"].set_index("case")
    assert list(rows.index) == ["fig12a", "fig12b", "fig13b"]
    assert bool(rows.loc["fig12a", "identically_zero"]) and not bool(rows.loc["fig12b", "identically_zero"])
    assert rows["det_relation_verified"].all()
    assert rows.loc["fig13b", "degree"] == 8
    assert set(out["text"]) == {"fig12a_paper_table", "fig12b_paper_table", "fig13b_paper_table"}
    assert out["certificates"]["paper_table"]["applies"] is False


def test_surface_entry_point(cfg, stage_dir):
    d, _ = stage_dir
    res = singularity.run_surface(cfg["singularity"], cfg["geometry"], "fig12b_paper_table", str(d / "polynomials_paper_table.json"))
    assert res["check_max_rel_error"] < 1e-9 and res["axis_x"].size == 12
    zero = singularity.run_surface(cfg["singularity"], cfg["geometry"], "fig12a_paper_table", str(d / "polynomials_paper_table.json"))
    assert zero["status"] == "identically_zero"


def test_conditioning_and_margins_tables(stage_dir):
    d, _ = stage_dir
    cond = pd.read_csv(d / "conditioning.csv")
    assert set(cond.analysis) == {"nominal", "workspace", "path", "perturbation"}
    assert (cond.analysis == "workspace").sum() == 20
    margins = pd.read_csv(d / "margins.csv")
    m0 = margins[margins.magnitude_deg == 0]
    assert (m0.position_margin_mm == 0).all() and (m0.rotation_margin_deg == 0).all()  # the nominal pose is singular
    assert (margins[margins.magnitude_deg == 5].position_margin_mm > 0).all()


def test_verdicts_entry_point(cfg, stage_dir):
    d, _ = stage_dir
    names = ("polynomials", "origin", "conditioning", "exact_dets", "relation", "margins")
    files = {"polynomials.csv": "polynomials", "origin_values.csv": "origin", "conditioning.csv": "conditioning",
             "exact_dets.csv": "exact_dets", "relation.json": "relation", "margins.csv": "margins"}
    inputs = {key: str(d / f) for f, key in files.items()}
    assert set(inputs) == set(names)
    verdicts = singularity.run_verdicts(inputs, load_registry(ROOT / cfg["registry"]))
    assert [v.id for v in verdicts] == ["J1", "Y1", "Y2", "Y3", "Y4", "Y5"]
    by_id = {v.id: v for v in verdicts}
    assert by_id["Y3"].verdict == "not_reproduced" and by_id["Y5"].verdict == "not_reproduced"
    assert by_id["J1"].reproduced_value["relation_exact_all_cases"] is True


def test_numeric_geometries_are_named_as_the_exact_ones(cfg):
    s = dict(cfg["singularity"], geometries=["paper_table", "control"])
    gs = singularity.numeric_geometries(s, cfg["geometry"])
    assert [g.name for g in gs] == ["paper_table", "control"]
    eg = singularity.stage_geometries(s, cfg["geometry"])
    assert np.array_equal(gs[1].a, eg[1].numeric.a)
