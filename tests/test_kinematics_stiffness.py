"""IK at the test pose (Eq. 46), geometry variants (Sec. 2.2, 4.1), stiffness sizing (Eqs. 41-45)."""

from __future__ import annotations

import math

import numpy as np
import pytest
import sympy as sp
from numpy.testing import assert_allclose

from isolator import leg_lengths, load_geometry
from isolator.geometry import joints_from_formula, joints_from_formula_exact, paper_table_joints_exact
from isolator.stiffness import (
    balanced_angle_deg,
    balanced_angle_exact,
    cartesian_stiffness,
    lateral_stiffness,
    outrigger_stiffness,
    stiffness_ratios,
    vertical_stiffness,
)


def test_ik_at_test_pose_independent(paper_geometry, test_pose):
    """Eq. 46 against a loop written here from the elementary rotations."""
    P, _ = test_pose
    a_, b_, g_ = np.radians([8.0, -5.0, 10.0])
    Rx = np.array([[1, 0, 0], [0, math.cos(a_), -math.sin(a_)], [0, math.sin(a_), math.cos(a_)]])
    Ry = np.array([[math.cos(b_), 0, math.sin(b_)], [0, 1, 0], [-math.sin(b_), 0, math.cos(b_)]])
    Rz = np.array([[math.cos(g_), -math.sin(g_), 0], [math.sin(g_), math.cos(g_), 0], [0, 0, 1]])
    R = Rz @ Ry @ Rx
    expected = [math.dist(P + R @ a, b) for a, b in zip(paper_geometry.a, paper_geometry.b, strict=True)]
    assert_allclose(leg_lengths(paper_geometry, P, R), expected, rtol=1e-14)
    # and the lengths the paper prints (Sec. 4.3), to their printed precision
    printed = [171.418, 167.8412, 161.807, 157.3133, 158.8102, 166.9887]
    assert_allclose(leg_lengths(paper_geometry, P, R), printed, atol=5e-4)


def test_ik_batch(paper_geometry, test_pose):
    P, R = test_pose
    Ps = np.stack([P, P + 1.0, P - 2.0])
    out = leg_lengths(paper_geometry, Ps, R)
    assert out.shape == (3, 6)
    for k in range(3):
        assert_allclose(out[k], leg_lengths(paper_geometry, Ps[k], R), rtol=1e-14)


@pytest.mark.parametrize(
    "P,R,match",
    [
        ([1, 2], np.eye(3), "P must have shape"),
        ([0, 0, np.nan], np.eye(3), "P contains NaN"),
        ([0, 0, 100], np.eye(2), "R must have shape"),
        ([0, 0, 100], 2 * np.eye(3), "R must be a rotation"),
    ],
)
def test_ik_rejects_bad_pose(paper_geometry, P, R, match):
    with pytest.raises(ValueError, match=match):
        leg_lengths(paper_geometry, P, R)


def test_formula_exact_matches_float():
    a, b = joints_from_formula_exact(None, 77, 225, 9, sp.Rational(34) * sp.pi / 180)
    af, bf = joints_from_formula(100, 77, 225, 9, 34)
    assert_allclose(np.array(a.evalf(30), dtype=float), af, rtol=1e-14)
    assert_allclose(np.array(b.evalf(30), dtype=float), bf, rtol=1e-14)
    # the exact form keeps sqrt(3) and cos/sin symbolic
    assert a[1, 0].has(sp.sqrt(3)) and a[0, 2].has(sp.sin(sp.Rational(34) * sp.pi / 180))


def test_table_exact_is_printed_decimals(paper_geometry):
    a, b = paper_table_joints_exact()
    assert a[0, 1] == sp.Rational(-845, 10) and b[1, 0] == sp.Rational(1884, 10)
    assert_allclose(np.array(a, dtype=float), paper_geometry.a, atol=0)


def test_variants_and_custom():
    g = load_geometry({"variant": "paper_formula", "theta_deg": 40})
    a, _ = joints_from_formula(100, 77, 225, 9, 40)
    assert_allclose(g.a, a)
    c = load_geometry({"variant": "custom", "joints": {"a": g.a.tolist(), "b": g.b.tolist()}})
    assert_allclose(c.b, g.b)
    with pytest.raises(ValueError, match="variant must be one of"):
        load_geometry("hexagon")
    with pytest.raises(ValueError, match="shape \\(6, 3\\)"):
        load_geometry({"variant": "custom", "joints": {"a": [[0, 0, 0]], "b": g.b.tolist()}})
    with pytest.raises(ValueError, match="'u'.*smaller than 'd'"):
        load_geometry({"variant": "paper_formula", "u": 300})


def test_eq45_series_stiffness():
    k = outrigger_stiffness(337, 84)
    # independent: compliance of the spring plus two rings in series
    assert_allclose(1 / k, 1 / 337 + 1 / 84 + 1 / 84, rtol=1e-15)
    assert_allclose(k, 37.3456, atol=5e-5)


def test_eqs41_43_consistent():
    th = np.linspace(5, 85, 17)
    kz = vertical_stiffness(1.0, th)
    kx, ky = lateral_stiffness(1.0, th)
    r1, r2 = stiffness_ratios(th)
    assert_allclose(kx / kz, r1, rtol=1e-13)
    assert_allclose(ky / kz, r2, rtol=1e-13)


def test_balanced_angle_exact():
    th = balanced_angle_exact()
    assert sp.simplify(sp.Rational(2, 3) * sp.cot(th) - 1) == 0
    assert sp.simplify(sp.tan(th) - sp.Rational(2, 3)) == 0 and 0 < th.evalf() < sp.pi / 2
    assert_allclose(balanced_angle_deg(), math.degrees(math.atan(2 / 3)), rtol=1e-14)


def test_cartesian_stiffness_against_spring_energy(formula_geometry):
    """K = J^T k J equals the Hessian of the leg-spring energy (no preload) by finite differences."""
    g = formula_geometry
    k = 37.0
    P0, R0 = g.nominal_position + np.array([1.0, -2.0, 3.0]), np.eye(3)
    L0 = leg_lengths(g, P0, R0)

    def energy(t):
        th = t[3:]
        ang = np.linalg.norm(th)
        K_ = np.array([[0, -th[2], th[1]], [th[2], 0, -th[0]], [-th[1], th[0], 0]])
        R = np.eye(3) if ang == 0 else np.eye(3) + math.sin(ang) / ang * K_ + (1 - math.cos(ang)) / ang**2 * K_ @ K_
        dl = leg_lengths(g, P0 + t[:3], R @ R0) - L0
        return 0.5 * k * np.sum(dl**2)

    h = 1e-5  # the torsional entry is small: h = 1e-4 leaves a 2e-4 relative truncation error
    H = np.zeros((6, 6))
    for i in range(6):
        for j in range(6):
            e_i, e_j = np.eye(6)[i] * h, np.eye(6)[j] * h
            H[i, j] = (energy(e_i + e_j) - energy(e_i - e_j) - energy(-e_i + e_j) + energy(-e_i - e_j)) / (4 * h * h)
    assert_allclose(cartesian_stiffness(g, k, P0, R0), H, rtol=1e-4, atol=1e-3)


def test_radial_legs_give_no_torsional_stiffness(formula_geometry):
    """All six legs of the Sec. 2.2 layout lie in planes through the z axis: K_rz,rz = 0."""
    g = formula_geometry
    K = cartesian_stiffness(g, 1.0, g.nominal_position, np.eye(3))
    assert abs(K[5, 5]) < 1e-9


def test_stiffness_matrix_ratio_of_radial_legs():
    """Legs at angle theta, radial: K_xx/K_zz = K_yy/K_zz = cot(theta)^2 / 2; balance at atan(1/sqrt 2)."""
    from isolator.reproduce import balanced_angle_stiffness_matrix, stiffness_matrix_ratios

    cfg = {"u": 77, "d": 225, "s": 9}
    for th in (20.0, 34.0, 50.0):
        assert_allclose(stiffness_matrix_ratios(cfg, th), [0.5 / math.tan(math.radians(th)) ** 2] * 2, rtol=1e-12)
    assert_allclose(balanced_angle_stiffness_matrix(cfg), math.degrees(math.atan(1 / math.sqrt(2))), atol=1e-8)
