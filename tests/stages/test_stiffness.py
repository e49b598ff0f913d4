"""isolator.stages.stiffness: the Fig. 6 routes (Eqs. 43, 44 on K = J^T k J) and the stage's verdicts."""

from __future__ import annotations

import math

import pytest
from numpy.testing import assert_allclose

from isolator.geometry import load_geometry
from isolator.ledger import load_registry
from isolator.stages import stiffness
from isolator.stages.stiffness import balanced_angle_stiffness_matrix, ratio_curve, stiffness_matrix_ratios

from ..conftest import ROOT

STIFFNESS = {"k_s": 337.0, "k_m": 84.0, "rated_load": 100.0, "theta_sweep_deg": {"start": 10, "stop": 80, "num": 8}}


def test_stiffness_matrix_ratio_of_radial_legs():
    """Legs at angle theta, radial: K_xx/K_zz = K_yy/K_zz = cot(theta)^2 / 2; balance at atan(1/sqrt 2)."""
    g = load_geometry({"u": 77, "d": 225, "s": 9})
    for th in (20.0, 34.0, 50.0):
        assert_allclose(stiffness_matrix_ratios(g, th), [0.5 / math.tan(math.radians(th)) ** 2] * 2, rtol=1e-12)
    assert_allclose(balanced_angle_stiffness_matrix(g), math.degrees(math.atan(1 / math.sqrt(2))), atol=1e-8)


def test_ratio_curve_columns_and_eq43():
    curve = ratio_curve(load_geometry("paper_table"), 10.0, 80.0, 8)
    assert list(curve.columns) == ["theta_deg", "r_k1", "r_k2", "K_ratio_x_z", "K_ratio_y_z"]
    t = [math.radians(v) for v in curve["theta_deg"]]
    assert_allclose(curve["r_k2"], [2 / 3 / math.tan(v) for v in t], rtol=1e-12)
    assert_allclose(curve["K_ratio_x_z"], [0.5 / math.tan(v) ** 2 for v in t], rtol=1e-9)


def test_run_parses_once_and_decides_its_claims():
    registry = load_registry(ROOT / "config" / "claims.yaml")
    sizing, curve, verdicts = stiffness.run({"variant": "paper_table"}, STIFFNESS, registry)
    assert [v.id for v in verdicts] == ["S1", "S2", "S3", "S4", "S5", "G1"]
    assert {v.id: v.verdict for v in verdicts}["S1"] == "reproduced"
    assert len(curve) == 8
    # the same stage on a Geometry object gives the same tables
    s2, c2, _ = stiffness.run(load_geometry("paper_table"), STIFFNESS, registry)
    assert sizing.equals(s2) and curve.equals(c2)
    theta = sizing.set_index("quantity").loc["theta_balanced_deg", "value"]
    assert_allclose(theta, math.degrees(math.atan(2 / 3)), rtol=1e-12)


def test_run_rejects_a_bad_geometry_before_work():
    registry = load_registry(ROOT / "config" / "claims.yaml")
    with pytest.raises(ValueError, match="unknown key 'colour'"):
        stiffness.run({"variant": "paper_table", "colour": "red"}, STIFFNESS, registry)


@pytest.mark.parametrize(
    "change,match",
    [
        ({"k_q": 1.0}, "stiffness: unknown key 'k_q'"),
        ({"theta_sweep_deg": {"start": 10, "stop": 80}}, "theta_sweep_deg needs start, stop and num"),
    ],
)
def test_run_rejects_a_bad_stiffness_section(change, match):
    registry = load_registry(ROOT / "config" / "claims.yaml")
    with pytest.raises(ValueError, match=match):
        stiffness.run("paper_table", {**STIFFNESS, **change}, registry)
    with pytest.raises(ValueError, match="stiffness: missing rated_load"):
        stiffness.run("paper_table", {k: v for k, v in STIFFNESS.items() if k != "rated_load"}, registry)
