"""Tests of isolator.stages.design: one sweep shard and the merge, on a small grid; the workflow's shard count."""

from __future__ import annotations

import copy

import numpy as np
import pandas as pd
import pytest
import yaml

from isolator.config import validate_config
from isolator.design import SWEEP_COLUMNS, design_grid, recommend_layout, sweep_layouts, workspace_sample
from isolator.geometry import load_geometry
from isolator.io import write_csv
from isolator.stages import design
from isolator.stiffness import outrigger_stiffness

from ..conftest import ROOT, run_snakemake


@pytest.fixture(scope="module")
def cfg():
    full = yaml.safe_load((ROOT / "config" / "config.yaml").read_text(encoding="utf-8"))
    d = copy.deepcopy(full["design"])
    d.update(alpha_deg={"start": 0, "stop": 60, "num": 5}, beta_deg={"start": 0, "stop": 60, "num": 5},
             theta_deg=[24, 44], workspace_samples=20,
             conditioning_map={"resolution": 5, "position_mm": 10, "orientation_deg": 6}, balance_tolerance=0.3)
    return {"geometry": full["geometry"], "stiffness": full["stiffness"], "workspace": full["workspace"], "design": d}


@pytest.fixture(scope="module")
def shards(cfg, tmp_path_factory):
    d = tmp_path_factory.mktemp("design")
    out = []
    for shard in range(3):  # 24, 34 (the paper's theta, added), 44
        theta, rows = design.run_sweep(shard, cfg["geometry"], cfg["stiffness"], cfg["workspace"], cfg["design"])
        write_csv(d / f"sweep_{shard}.csv", rows)
        out.append((theta, rows, d / f"sweep_{shard}.csv"))
    return out


def test_sweep_shard_equals_the_library_call(cfg, shards):
    g, d = cfg["geometry"], cfg["design"]
    alphas, betas, thetas = design_grid(d, g["theta_deg"])
    assert [t for t, _, _ in shards] == thetas == [24.0, 34.0, 44.0]
    P, R = workspace_sample(cfg["workspace"], 20, int(d["seed"]))
    k_d = outrigger_stiffness(float(cfg["stiffness"]["k_s"]), float(cfg["stiffness"]["k_m"]))
    direct = sweep_layouts(g, k_d, alphas, betas, 44.0, P, R, float(d["min_joint_spacing_mm"]), float(d["balance_tolerance"]),
                           d["max_outrigger_misalignment_deg"], float(g["theta_deg"]))
    pd.testing.assert_frame_equal(shards[2][1], direct)
    assert list(shards[0][1].columns) == list(SWEEP_COLUMNS) and len(shards[0][1]) == 25
    assert shards[1][1].paper_layout.sum() == 1


def test_study_merges_recommends_and_compares(cfg, shards):
    out = design.run_study([p for _, _, p in shards], cfg["geometry"], cfg["stiffness"], cfg["workspace"], cfg["design"])
    assert len(out["sweep"]) == 75
    best = recommend_layout(out["sweep"])
    assert (best.theta_deg, best.alpha_deg, best.beta_deg) == (out["best"].theta_deg, out["best"].alpha_deg, out["best"].beta_deg)
    text = out["recommended_yaml"]
    assert text.startswith("# The recommended joint layout of the design study")
    overlay = yaml.safe_load(text)
    validate_config({"geometry": overlay["geometry"]})
    rec = load_geometry(overlay["geometry"])
    assert rec.name == "recommended"
    assert list(out["comparison"].columns) == ["quantity", "unit", "paper_table", "paper_family", "recommended"]
    cm = out["conditioning_map"]
    assert set(cm.geometry) == {"paper_table", "recommended"} and len(cm) == 2 * 2 * 25
    assert np.all((cm.inverse_condition >= 0) & (cm.inverse_condition <= 1))
    for axis in out["edges"]:
        assert axis in ("theta_deg", "alpha_deg", "beta_deg") and axis in text


@pytest.mark.parametrize("thetas", [[14, 34.0, 54], [54, 14]])
def test_workflow_plans_one_sweep_shard_per_distinct_theta(workflow_copy, thetas):
    # design.smk counts the shards from the config alone (no import of isolator.design at parse time);
    # the paper's theta (34) is added once, as design_grid does
    overlay = workflow_copy / "thetas.yaml"
    overlay.write_text(yaml.safe_dump({"design": {"theta_deg": thetas}}), encoding="utf-8")
    proc = run_snakemake(workflow_copy, "-n", "--configfile", "config/quick.yaml", str(overlay), "--", "results/design/sweep.csv")
    assert proc.returncode == 0, proc.stderr[-2000:]
    grid = {"theta_deg": thetas, "alpha_deg": {"start": 0, "stop": 1, "num": 2}, "beta_deg": {"start": 0, "stop": 1, "num": 2}}
    n = len(design_grid(grid, 34)[2])
    assert n == 3
    jobs = [line.split() for line in proc.stdout.splitlines() if line.startswith("design_sweep ")]
    assert jobs and int(jobs[0][1]) == n


def test_design_smk_imports_nothing_heavy():
    text = (ROOT / "workflow" / "rules" / "design.smk").read_text(encoding="utf-8")
    assert "import" not in "\n".join(line for line in text.splitlines() if not line.lstrip().startswith("#"))
    assert sum(line.startswith("use rule ") for line in text.splitlines()) == 8
