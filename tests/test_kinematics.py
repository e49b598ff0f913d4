"""Tests of isolator.kinematics: IK (Eq. 46), THE line Jacobian (three row forms), its conditioning and THE
singular threshold."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from isolator.geometry import layout_family, load_geometry
from isolator.kinematics import (
    SINGULAR_INVERSE_CONDITION,
    condition_number,
    conditioning,
    inverse_condition,
    is_singular,
    leg_lengths,
    line_jacobian,
    platform_radius,
    singular_values,
)
from isolator.quaternion import rotation_from_euler, rotation_from_quaternion
from isolator.singular.exact import exact_geometry
from isolator.workspace import quaternion_from_rotvec_deg

CONTROL = {"perturbation_mm": 1.0, "seed": 20230562}


def _poses(n: int = 6, seed: int = 4) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    P = np.array([0.0, 0.0, 100.0]) + rng.uniform(-15, 15, size=(n, 3))
    R = rotation_from_euler(rng.uniform(-12, 12, size=(n, 3)), degrees=True)
    return P, R


def _rotated(R: np.ndarray, omega: np.ndarray, t: float) -> np.ndarray:
    """exp(t [omega]x) R: rotation by |omega| t (radians) about omega, in the base frame."""
    return rotation_from_quaternion(quaternion_from_rotvec_deg(np.degrees(t * omega))) @ R


@pytest.mark.parametrize("name", ["paper_table", "control"])
def test_unit_rows_are_the_derivative_of_eq46_by_finite_differences(name):
    g = exact_geometry(name, control=CONTROL).numeric
    rng = np.random.default_rng(7)
    P, R = _poses()
    t = 1e-6
    for p, r in zip(P, R, strict=True):
        v, w = rng.normal(size=3), rng.normal(size=3) * 0.01  # mm per unit t, rad per unit t
        fd = (leg_lengths(g, p + t * v, _rotated(r, w, t)) - leg_lengths(g, p - t * v, _rotated(r, w, -t))) / (2 * t)
        assert_allclose(line_jacobian(g, p, r, "unit") @ np.concatenate([v, w]), fd, rtol=1e-6, atol=1e-7)


def test_leg_and_scaled_rows_are_row_and_column_scalings_of_the_unit_rows(paper_geometry):
    g = paper_geometry
    P, R = _poses()
    J = line_jacobian(g, P, R, "unit")
    L = leg_lengths(g, P, R)
    assert_allclose(line_jacobian(g, P, R, "leg"), L[..., None] * J, rtol=1e-13, atol=1e-10)
    S = line_jacobian(g, P, R, "scaled")
    r = platform_radius(g)
    assert r == pytest.approx(np.max(np.linalg.norm(g.a, axis=1)), rel=1e-15)
    assert np.array_equal(S[..., :3], J[..., :3])
    assert_allclose(S[..., 3:] * r, J[..., 3:], rtol=1e-14, atol=1e-12)
    # det J_leg = prod(l_i) det J_unit
    assert_allclose(np.linalg.det(line_jacobian(g, P, R, "leg")), L.prod(axis=-1) * np.linalg.det(J), rtol=1e-8)


def test_batches_equal_pose_by_pose_bit_for_bit():
    g = layout_family(100.0, 77.0, 225.0, 9.0, 34.0, 10.0, 50.0)
    P, R = _poses(8)
    for rows in ("unit", "leg", "scaled"):
        batch = line_jacobian(g, P.reshape(2, 4, 3), R.reshape(2, 4, 3, 3), rows)
        single = np.array([line_jacobian(g, p, r, rows) for p, r in zip(P, R, strict=True)]).reshape(2, 4, 6, 6)
        assert np.array_equal(batch, single)


def test_condition_numbers_against_numpy(paper_geometry):
    g = layout_family(100.0, 77.0, 225.0, 9.0, 34.0, 27.5, 5.0)
    P, R = _poses()
    for rows in ("unit", "scaled"):
        J = line_jacobian(g, P, R, rows)
        cond, smin = condition_number(g, P, R, rows)
        assert np.array_equal(cond, np.linalg.cond(J))
        assert_allclose(smin, np.linalg.svd(J, compute_uv=False)[..., -1], rtol=1e-14)
        inv, smin2 = inverse_condition(g, P, R, rows)
        assert_allclose(inv * cond, 1.0, rtol=1e-14)
        assert np.array_equal(smin, smin2)
    s = singular_values(g, P, R, "scaled")
    assert np.all(np.diff(s, axis=-1) <= 0)
    d = conditioning(g, P[0], R[0])
    assert d["inverse_condition_number"] == pytest.approx(s[0, -1] / s[0, 0], rel=1e-15)
    assert d["smallest_singular_value"] == pytest.approx(s[0, -1], rel=1e-15)
    # the untwisted paper table is singular: sigma_min is rounding, cond inf or huge
    c0, _ = condition_number(paper_geometry, paper_geometry.nominal_position, np.eye(3))
    assert c0 > 1e12


def test_one_singular_threshold_separates_singular_and_regular_poses(paper_geometry):
    assert SINGULAR_INVERSE_CONDITION == 1e-9
    table, formula = paper_geometry, load_geometry("paper_formula")
    control = exact_geometry("control", control=CONTROL).numeric
    crossed = layout_family(100.0, 77.0, 225.0, 9.0, 34.0, 10.0, 50.0)
    test_R = rotation_from_euler([8.0, -5.0, 10.0], degrees=True)
    P0 = np.array([0.0, 0.0, 100.0])
    singular = [(table, np.eye(3)), (formula, np.eye(3)), (formula, test_R)]
    regular = [(table, test_R), (control, np.eye(3)), (control, test_R), (crossed, np.eye(3)), (crossed, test_R)]
    for g, R in singular:
        assert inverse_condition(g, P0, R)[0] < 1e-15 and bool(is_singular(g, P0, R))
    for g, R in regular:
        assert inverse_condition(g, P0, R)[0] > 1e-6 and not bool(is_singular(g, P0, R))
    Rb = np.stack([np.eye(3), test_R])
    assert is_singular(table, np.broadcast_to(P0, (2, 3)), Rb).tolist() == [True, False]


def test_bad_arguments_raise_one_line_errors(paper_geometry):
    P, R = np.array([0.0, 0.0, 100.0]), np.eye(3)
    with pytest.raises(ValueError, match="rows must be one of unit, leg, scaled"):
        line_jacobian(paper_geometry, P, R, "normalised")
    with pytest.raises(TypeError, match="geometry must be a Geometry"):
        line_jacobian("paper_table", P, R)
    with pytest.raises(ValueError, match="R must be a rotation"):
        condition_number(paper_geometry, P, 2 * R)
    with pytest.raises(ValueError, match="P must have shape"):
        inverse_condition(paper_geometry, [1.0, 2.0], R)


# ---- IK, Eq. 46 (moved from tests/test_kinematics_stiffness.py) ----------------------------------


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
