"""Tests of isolator.stages.workspace: the shards' numbers recomputed from their arrays, determinism, the merge,
the orientation-origin findings, errors, and the workflow's shard list (dry run)."""

from __future__ import annotations

from collections import deque

import numpy as np
import pandas as pd
import pytest
import yaml

from isolator.config import validate_config
from isolator.geometry import load_geometry
from isolator.kinematics import SINGULAR_INVERSE_CONDITION, leg_lengths
from isolator.quaternion import rotation_from_euler
from isolator.reach import KINDS
from isolator.stages import workspace

from ..conftest import ROOT, run_snakemake


@pytest.fixture(scope="module")
def cfg():
    full = yaml.safe_load((ROOT / "config" / "config.yaml").read_text(encoding="utf-8"))
    full["reach"] = {
        "position": {"rel_gap": 0.2, "max_cells": 60000},
        "orientation": {"rel_gap": 0.4, "max_cells": 30000},
        "capability": {"n_axes": 150, "step_deg": 1.0, "max_deg": 40, "bisections": 10},
        "grid_resolution": 15,
    }
    validate_config(full)
    return full


def shard(cfg, kind, name="paper_table"):
    return workspace.run(
        kind,
        name,
        cfg["geometry"],
        cfg["workspace"],
        cfg["reach"],
        cfg["poses"]["test_pose"],
        cfg["poses"]["initial_guess"],
    )


@pytest.fixture(scope="module")
def shards(cfg):
    return {kind: shard(cfg, kind) for kind in KINDS}


def bfs_component(ok, seed):
    """Independent flood fill (6-neighbours) of a boolean grid from seed."""
    seen = np.zeros(ok.shape, bool)
    if not ok[seed]:
        return seen
    q = deque([seed])
    seen[seed] = True
    while q:
        i = q.popleft()
        for ax in range(3):
            for s in (-1, 1):
                j = list(i)
                j[ax] += s
                j = tuple(j)
                if all(0 <= j[k] < ok.shape[k] for k in range(3)) and ok[j] and not seen[j]:
                    seen[j] = True
                    q.append(j)
    return seen


def test_columns_and_kinds(shards):
    for kind, (rows, _) in shards.items():
        assert list(rows.columns[:10]) == workspace.SUMMARY_COLUMNS
        assert set(rows.kind) == {kind}
    assert list(shards["constant_orientation"][0].case) == ["zero", "test_pose", "initial_guess"]


def test_numbers_recomputed_from_arrays(shards, cfg):
    for kind in ("constant_orientation", "orientation"):
        rows, arr = shards[kind]
        unit = "mm3" if kind == "constant_orientation" else "deg3"
        for _, r in rows.iterrows():
            c = r.case
            v = arr[f"{c}_cell_volume"]
            lower = float(np.dot(arr[f"{c}_n_inside"], v))
            est = lower + int(arr[f"{c}_n_centre_in"]) * v[-1]
            upper = lower + int(arr[f"{c}_n_undecided"][-1]) * v[-1]
            np.testing.assert_allclose(
                [r[f"ci_low_{unit}"], r[f"volume_{unit}"], r[f"ci_high_{unit}"]], [lower, est, upper], rtol=1e-12
            )
            assert lower <= est <= upper
            # the share: an independent flood fill over reachable, regular nodes of the nominal determinant sign
            nominal_inv, nominal_sign = arr[f"{c}_nominal"]
            ok = arr[f"{c}_reachable"] & (np.nan_to_num(arr[f"{c}_inverse_condition"]) >= SINGULAR_INVERSE_CONDITION)
            ok &= arr[f"{c}_det_sign"] == nominal_sign
            comp = (
                bfs_component(ok, tuple(int(i) for i in arr[f"{c}_seed"]))
                if nominal_inv >= SINGULAR_INVERSE_CONDITION
                else ok & False
            )
            np.testing.assert_array_equal(comp, arr[f"{c}_component"])
            assert r.singular_free_share == pytest.approx(comp.sum() / arr[f"{c}_reachable"].sum(), abs=1e-15)
    rows, arr = shards["orientation_capability"]
    for _, r in rows.iterrows():
        assert r.capability_deg == pytest.approx(arr[f"{r.case}_reach_deg"].min(), abs=0)
        assert r.singular_free_capability_deg == pytest.approx(arr[f"{r.case}_regular_deg"].min(), abs=0)
        assert r.capability_low_deg <= r.capability_deg


def test_volume_against_monte_carlo(shards):
    """Independent route: the hit rate of seeded uniform points in the outer box, within 4 standard errors (+ bounds)."""
    rows, arr = shards["constant_orientation"]
    g = load_geometry("paper_table")
    r = rows[rows.case == "test_pose"].iloc[0]
    box = arr["test_pose_outer_box"]
    rng = np.random.default_rng(11)
    n = 200_000
    P = box[:, 0] + (box[:, 1] - box[:, 0]) * rng.random((n, 3))
    L = leg_lengths(g, P, rotation_from_euler(np.radians([8.0, -5.0, 10.0])))
    hit = np.all((L >= 147.1) & (L <= 172.9), axis=1) & (P[:, 2] >= g.b[:, 2].max())
    vbox = float(np.prod(box[:, 1] - box[:, 0]))
    mc, se = hit.mean() * vbox, vbox * np.sqrt(hit.mean() * (1 - hit.mean()) / n)
    assert r.ci_low_mm3 - 4 * se <= mc <= r.ci_high_mm3 + 4 * se
    assert abs(mc - r.volume_mm3) <= 0.02 * r.volume_mm3


def test_deterministic_bit_for_bit(cfg, shards):
    again, arr = shard(cfg, "constant_orientation")
    pd.testing.assert_frame_equal(again, shards["constant_orientation"][0], check_exact=True)
    np.testing.assert_array_equal(
        arr["zero_inverse_condition"], shards["constant_orientation"][1]["zero_inverse_condition"]
    )


def test_table_layout_findings(shards):
    summary = workspace.run_merge([rows for rows, _ in shards.values()])
    assert list(summary.columns[:10]) == workspace.SUMMARY_COLUMNS and len(summary) == 7
    f = workspace.origin_findings(summary)
    nominal = f[f.position_mm == "0 0 100"].iloc[0]
    # the table layout's orientation origin is singular at the nominal position: no singularity-free ball
    assert nominal.origin_singular and nominal.singular_free_capability_deg == 0.0 and nominal.capability_deg > 5
    co = summary[summary.kind == "constant_orientation"].set_index("case")
    assert co.loc["zero", "singular_free_share"] == 0.0  # R = I is singular at every position of this layout
    assert co.loc["zero", "z_min_mm"] < 100 < co.loc["zero", "z_max_mm"]
    assert not co["floor_reached"].astype(bool).any()  # the workspace is not cut by the base plane


@pytest.mark.parametrize(
    "call, match",
    [
        (lambda c: workspace.run("volume", "paper_table", c["geometry"], c["workspace"], c["reach"], {}, {}), "kind"),
        (lambda c: workspace.run("orientation", "nope", c["geometry"], c["workspace"], c["reach"], {}, {}), "nope"),
        (
            lambda c: workspace.run(
                "orientation", "paper_table", c["geometry"], c["workspace"], dict(c["reach"], extra=1), {}, {}
            ),
            "extra",
        ),
        (
            lambda c: workspace.run(
                "orientation", "paper_table", c["geometry"], {"leg_range_mm": [180, 150]}, c["reach"], {}, {}
            ),
            "leg_range",
        ),
        (lambda c: workspace.run_merge([]), "no shard"),
    ],
)
def test_bad_input_one_line(cfg, call, match):
    with pytest.raises(ValueError, match=match) as exc:
        call(cfg)
    assert "\n" not in str(exc.value)


def test_custom_geometry_by_name(cfg):
    g = load_geometry("paper_table").as_config()
    g["name"] = "mine"
    assert workspace.stage_geometry("mine", g).name == "mine"
    with pytest.raises(ValueError, match="mine"):
        workspace.stage_geometry("other", g)


def test_workflow_shards_dry_run(workflow_copy):
    proc = run_snakemake(
        workflow_copy, "-n", "--configfile", "config/quick.yaml", "--", "results/workspace/summary.csv"
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    for g in ("paper_table", "paper_formula", "recommended"):
        for k in KINDS:
            assert f"results/workspace/shard_{g}_{k}.csv" in proc.stdout


def test_workflow_custom_geometry_shards(workflow_copy):
    from isolator.geometry import layout_family

    geometry = layout_family(100, 77, 225, 9, 34, 20, 40).as_config()
    geometry["name"] = "mine"
    (workflow_copy / "mine.yaml").write_text(yaml.safe_dump({"geometry": geometry}), encoding="utf-8")
    proc = run_snakemake(workflow_copy, "-n", "--configfile", "config/quick.yaml", "mine.yaml", "--",
                         "results/workspace/summary.csv")  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "results/workspace/shard_mine_orientation_capability.csv" in proc.stdout


def test_an_orientation_with_no_reachable_position_gives_an_empty_row(cfg):
    """At a tilt the stroke cannot reach, the constant-orientation shard reports volume 0 and share 0 (a default
    run once stopped here: the empty set's bounding box is NaN and the section grid refused it)."""
    tilted = {"P": cfg["poses"]["initial_guess"]["P"], "euler_deg": [30.0, -30.0, 30.0]}
    R = rotation_from_euler(np.array(tilted["euler_deg"]), degrees=True)
    g = load_geometry({k: cfg["geometry"][k] for k in ("variant", "h", "u", "d", "s", "theta_deg")})
    lo, hi = cfg["workspace"]["leg_range_mm"]
    # independent check that nothing is reachable at that tilt: a dense sample of the search region
    rng = np.random.default_rng(7)
    P = rng.uniform([-200, -200, 0], [200, 200, 300], size=(200_000, 3))
    L = leg_lengths(g, P, np.broadcast_to(R, (len(P), 3, 3)))
    assert not np.any(np.all((L >= lo) & (L <= hi), axis=1))
    rows, arrays = workspace.run(
        "constant_orientation", "paper_table", cfg["geometry"], cfg["workspace"], cfg["reach"],
        cfg["poses"]["test_pose"], tilted,
    )  # fmt: skip
    row = rows.set_index("orientation_deg").loc["30 -30 30"]
    assert row["volume_mm3"] == 0.0 and row["singular_free_share"] == 0.0
    assert not arrays["initial_guess_reachable"].any()
