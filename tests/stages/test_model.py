"""Tests of isolator.stages.model: the Sec. 4.3 comparison tables and the model verdicts."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

from isolator.geometry import load_geometry
from isolator.kinematics import leg_lengths
from isolator.ledger import load_registry
from isolator.model.quadratic import quadratic_system
from isolator.quaternion import dual_quaternion_from_pose, rotation_from_euler
from isolator.stages.model import block_match_summary, model_verdicts, q_comparison_rows

REGISTRY = Path(__file__).resolve().parents[2] / "config" / "claims.yaml"
TEST_P = (5.0, 15.0, 100.0)
TEST_EULER = (8.0, -5.0, 10.0)


@pytest.fixture(scope="module")
def registry():
    return load_registry(REGISTRY)


def _pose_x(geometry, P, euler_deg):
    R = rotation_from_euler(np.asarray(euler_deg, dtype=float), degrees=True)
    return leg_lengths(geometry, P, R), dual_quaternion_from_pose(P, R)


def test_printed_q412_matches_swapped_order(registry):
    rows = q_comparison_rows(load_geometry("paper_table"), registry, ["swapped_x", "stated_x"])
    sw = [r for r in rows if r["reading"] == "swapped_x" and r["block"] in ("Q_412", "Q_422")]
    assert len(sw) == 32 and all(r["match"] for r in sw)
    assert max(r["abs_error"] for r in sw) < 1e-9
    st_ = [r for r in rows if r["reading"] == "stated_x" and r["block"] == "Q_412"]
    # stated x: the cross block is the transpose, i.e. the sign of each nonzero entry flips
    assert sum(not r["match"] for r in st_) == 6
    for r in st_:
        assert_allclose(r["derived_value"], -r["paper_value"], atol=1e-9)


def test_recorded_differences_q522_q622(registry):
    rows = q_comparison_rows(load_geometry("paper_table"), registry, ["swapped_x"])
    bad = sorted((r["block"], r["row"], r["col"]) for r in rows if not r["match"] and r["row"] is not None)
    assert bad == [("Q_522", 4, 3), ("Q_622", 3, 4), ("Q_622", 4, 3)]
    for r in rows:
        if (r["block"], r["row"], r["col"]) in bad:
            assert_allclose(abs(r["derived_value"]), 54.72, atol=1e-9)
            assert abs(r["paper_value"]) == 54.8
    unplaced = [r for r in rows if r["row"] is None]
    assert len(unplaced) == 1 and unplaced[0]["paper_value"] == -3020.0


def test_paper_formula_joints_do_not_reproduce_printed_blocks(registry):
    rows = q_comparison_rows(load_geometry("paper_formula"), registry, ["swapped_x"])
    assert sum(not r["match"] for r in rows) > 30


def test_no_joint_permutation_needed(registry):
    full = [r for r in block_match_summary(load_geometry("paper_table"), registry) if r["matched"] == r["placed"]]
    assert {(r["block"], r["reading"], r["joint"]) for r in full} == {
        ("Q_412", "swapped_x", 4), ("Q_412", "stated_x_eq48", 4),
        ("Q_422", "swapped_x", 4), ("Q_422", "swapped_x_eq48", 4),
        ("Q_512", "swapped_x", 5), ("Q_512", "stated_x_eq48", 5),
        ("Q_612", "swapped_x", 6), ("Q_612", "stated_x_eq48", 6),
    }  # fmt: skip


def test_verdicts(registry):
    vs = {v.id: v for v in model_verdicts(registry, TEST_P, TEST_EULER, load_geometry("paper_table"))}
    assert set(vs) == {"M1", "K5", "K6", "K7", "K8"}
    assert vs["K5"].verdict == "reproduced"
    assert vs["K5"].abs_error <= vs["K5"].tolerance
    assert vs["M1"].verdict == "not_reproduced"
    assert all(vs[k].verdict == "not_reproduced" for k in ("K6", "K7", "K8"))
    only = model_verdicts(registry, TEST_P, TEST_EULER, load_geometry("paper_table"), claim_ids=["M1", "K6"])
    assert [v.id for v in only] == ["M1", "K6"]
    with pytest.raises(ValueError, match="claim_ids"):
        model_verdicts(registry, TEST_P, TEST_EULER, load_geometry("paper_table"), claim_ids=["Z9"])


def test_constant_vector_test_pose(registry):
    g = load_geometry("paper_table")
    lengths, _ = _pose_x(g, TEST_P, TEST_EULER)
    _, C = quadratic_system(g, lengths)
    paper = np.array(registry["claims"][[c["id"] for c in registry["claims"]].index("K5")]["paper_value"]["C"])
    tol = np.array([0.05] * 3 + [0.5] + [0.05] * 2 + [0.5, 0.5])
    assert np.all(np.abs(C - paper) <= tol)
