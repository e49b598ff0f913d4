"""Tests of isolator.model.quadratic: f(x) = x^T Q x / 2 + C and J(x) (Eqs. 27, 32, 35, 36)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose

from isolator.geometry import load_geometry
from isolator.kinematics import leg_lengths
from isolator.model.quadratic import jacobian, quadratic_system, residual
from isolator.quaternion import dual_quaternion_from_pose, rotation_from_euler

TEST_P = (5.0, 15.0, 100.0)
TEST_EULER = (8.0, -5.0, 10.0)


def _pose_x(geometry, P, euler_deg):
    R = rotation_from_euler(np.asarray(euler_deg, dtype=float), degrees=True)
    return leg_lengths(geometry, P, R), dual_quaternion_from_pose(P, R)


@settings(max_examples=40, deadline=None)
@given(
    variant=st.sampled_from(["paper_table", "paper_formula"]),
    P=st.tuples(st.floats(-15, 15), st.floats(-15, 15), st.floats(85, 115)),
    euler=st.tuples(st.floats(-15, 15), st.floats(-15, 15), st.floats(-30, 30)),
)
def test_residual_vanishes_at_ik_pose(variant, P, euler):
    g = load_geometry(variant)
    lengths, x = _pose_x(g, P, euler)
    Q, C = quadratic_system(g, lengths)
    f = residual(Q, C, x)
    assert f.shape == (8,)
    assert_allclose(f, 0.0, atol=1e-6, rtol=0)  # mm^2; |C| ~ 3e4


def test_residual_and_jacobian_batch_shapes():
    g = load_geometry("paper_table")
    lengths, x = _pose_x(g, TEST_P, TEST_EULER)
    Q, C = quadratic_system(g, lengths)
    xb = np.stack([x, x * 1.01, x * 0.99]).reshape(3, 1, 8)
    assert residual(Q, C, xb).shape == (3, 1, 8)
    assert jacobian(Q, xb).shape == (3, 1, 8, 8)
    assert_allclose(residual(Q, C, xb)[0, 0], residual(Q, C, x), rtol=0, atol=0)


def test_eq48_dual_part_sign_does_not_solve_the_leg_equations():
    g = load_geometry("paper_table")
    lengths, x = _pose_x(g, TEST_P, TEST_EULER)
    Q, C = quadratic_system(g, lengths)
    x48 = x.copy()
    x48[4:] *= -1.0
    f = residual(Q, C, x48)
    assert np.abs(f[:6]).min() > 100.0  # mm^2: q_d = -P q_r / 2 is not a solution of Eq. 27
    assert_allclose(f[6:], 0.0, atol=1e-12)  # but still a unit dual quaternion


def test_jacobian_matches_central_differences():
    g = load_geometry("paper_formula")
    rng = np.random.default_rng(11)
    Q, C = quadratic_system(g, np.full(6, 160.0))
    h = 1e-4
    for _ in range(5):
        x = np.concatenate([rng.normal(size=4), rng.normal(scale=30, size=4)])
        J = jacobian(Q, x)
        fd = np.empty((8, 8))
        for k in range(8):
            e = np.zeros(8)
            e[k] = h
            fd[:, k] = (residual(Q, C, x + e) - residual(Q, C, x - e)) / (2 * h)
        assert_allclose(J, fd, rtol=1e-7, atol=1e-4)


def test_eq36_identity():
    # f(x) = J(x) x / 2 + C (Eq. 36) holds because every f_i is a homogeneous quadratic plus C_i
    g = load_geometry("paper_table")
    lengths, x = _pose_x(g, TEST_P, TEST_EULER)
    Q, C = quadratic_system(g, lengths)
    y = x + 0.1
    assert_allclose(residual(Q, C, y), jacobian(Q, y) @ y / 2 + C, rtol=1e-12, atol=1e-8)


@pytest.mark.parametrize(
    "bad",
    [
        np.full(5, 160.0),
        np.array([160, 160, 160, 160, 160, np.nan]),
        np.array([160, 160, 160, 160, 160, -1.0]),
        np.full((6, 1), 160.0),
    ],
)
def test_quadratic_system_rejects_bad_lengths(bad):
    with pytest.raises(ValueError, match="lengths"):
        quadratic_system(load_geometry("paper_table"), bad)


def test_quadratic_system_returns_fresh_copy():
    Q1, _ = quadratic_system(load_geometry("paper_table"), np.full(6, 160.0))
    Q1[0, 0, 0] = 1e9
    Q2, _ = quadratic_system(load_geometry("paper_table"), np.full(6, 160.0))
    assert Q2[0, 0, 0] != 1e9
