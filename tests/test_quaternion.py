"""Properties of the quaternion and dual-quaternion algebra (Eqs. 1-15, 17, 20, 21, 24).

Quaternions are (q1, q2, q3, q0), vector part first; dual quaternions (q_r, q_d).
"""

from __future__ import annotations

import numpy as np
from hypothesis import given
from hypothesis import strategies as st
from numpy.testing import assert_allclose

from isolator import quaternion as qt

finite = st.floats(-10, 10, allow_nan=False, allow_infinity=False)
quat = st.lists(finite, min_size=4, max_size=4).map(np.array)
vec3 = st.lists(finite, min_size=3, max_size=3).map(np.array)
angle = st.floats(-np.pi / 2 + 1e-3, np.pi / 2 - 1e-3)


@st.composite
def unit_quat(draw):
    q = draw(quat)
    n = np.linalg.norm(q)
    if n < 1e-3:
        q = np.array([0.0, 0.0, 0.0, 1.0])
        n = 1.0
    return q / n


@st.composite
def pose(draw):
    P = draw(st.lists(st.floats(-200, 200), min_size=3, max_size=3).map(np.array))
    R = qt.rotation_from_quaternion(draw(unit_quat()))
    return P, R


def hamilton_matrix(q):
    """Left-multiplication matrix of q, built from i, j, k rules independently of Eq. 1."""
    x, y, z, w = q
    return np.array([[w, -z, y, x], [z, w, -x, y], [-y, x, w, z], [-x, -y, -z, w]])


def test_basis_rules():
    i, j, k, one = np.eye(4)
    assert_allclose(qt.quaternion_multiply(i, j), k, atol=0)
    assert_allclose(qt.quaternion_multiply(j, i), -k, atol=0)
    assert_allclose(qt.quaternion_multiply(j, k), i, atol=0)
    assert_allclose(qt.quaternion_multiply(k, i), j, atol=0)
    for e in (i, j, k):
        assert_allclose(qt.quaternion_multiply(e, e), -one, atol=0)


@given(quat, quat)
def test_product_matches_matrix_form(p, q):
    assert_allclose(qt.quaternion_multiply(p, q), hamilton_matrix(p) @ q, rtol=1e-12, atol=1e-9)


@given(quat, quat, quat)
def test_associativity(p, q, r):
    lhs = qt.quaternion_multiply(qt.quaternion_multiply(p, q), r)
    rhs = qt.quaternion_multiply(p, qt.quaternion_multiply(q, r))
    assert_allclose(lhs, rhs, rtol=1e-10, atol=1e-8)


@given(quat, quat)
def test_norm_multiplicative(p, q):
    assert_allclose(
        qt.quaternion_norm(qt.quaternion_multiply(p, q)),
        qt.quaternion_norm(p) * qt.quaternion_norm(q),
        rtol=1e-10,
        atol=1e-9,
    )


@given(quat, quat)
def test_conjugate_of_product(p, q):
    lhs = qt.quaternion_conjugate(qt.quaternion_multiply(p, q))
    rhs = qt.quaternion_multiply(qt.quaternion_conjugate(q), qt.quaternion_conjugate(p))
    assert_allclose(lhs, rhs, rtol=1e-12, atol=1e-9)


@given(unit_quat())
def test_unit_inverse_is_conjugate(q):
    assert_allclose(qt.quaternion_inverse(q), qt.quaternion_conjugate(q), atol=1e-12)
    assert_allclose(qt.quaternion_multiply(q, qt.quaternion_conjugate(q)), [0, 0, 0, 1], atol=1e-12)


@given(unit_quat(), vec3)
def test_rotation_by_sandwich_equals_matrix(q, v):
    assert_allclose(qt.rotate_vector(q, v), qt.rotation_from_quaternion(q) @ v, rtol=1e-10, atol=1e-9)


@given(unit_quat())
def test_rotation_orthonormal_and_sign_invariant(q):
    R = qt.rotation_from_quaternion(q)
    assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
    assert_allclose(np.linalg.det(R), 1.0, atol=1e-12)
    assert_allclose(qt.rotation_from_quaternion(-q), R, atol=1e-15)


@given(unit_quat())
def test_quaternion_from_rotation_round_trip(q):
    back = qt.quaternion_from_rotation(qt.rotation_from_quaternion(q))
    assert back[3] >= 0
    # q and -q are the same rotation; at q0 = 0 either sign is a valid answer
    err = min(np.abs(back - q).max(), np.abs(back + q).max())
    assert err < 1e-9
    if abs(q[3]) > 1e-6:
        assert_allclose(back, q if q[3] > 0 else -q, atol=1e-9)


@given(angle, angle, angle)
def test_euler_matches_elementary_rotations(a, b, g):
    ca, sa, cb, sb, cg, sg = np.cos(a), np.sin(a), np.cos(b), np.sin(b), np.cos(g), np.sin(g)
    Rx = np.array([[1, 0, 0], [0, ca, -sa], [0, sa, ca]])
    Ry = np.array([[cb, 0, sb], [0, 1, 0], [-sb, 0, cb]])
    Rz = np.array([[cg, -sg, 0], [sg, cg, 0], [0, 0, 1]])
    R = qt.rotation_from_euler([a, b, g])
    assert_allclose(R, Rz @ Ry @ Rx, atol=1e-12)
    assert_allclose(qt.euler_from_rotation(R), [a, b, g], atol=1e-8)


@given(pose())
def test_pose_dual_quaternion_round_trip_and_unit_constraints(pr):
    P, R = pr
    x = qt.dual_quaternion_from_pose(P, R)
    assert_allclose(qt.unit_dual_quaternion_residual(x), [0.0, 0.0], atol=1e-9)
    assert_allclose(qt.dual_quaternion_norm(x), [1.0, 0.0], atol=1e-9)
    P2, R2 = qt.pose_from_dual_quaternion(x)
    assert_allclose(P2, P, atol=1e-9)
    assert_allclose(R2, R, atol=1e-12)


@given(pose(), vec3)
def test_transform_point_is_eq21(pr, a):
    P, R = pr
    x = qt.dual_quaternion_from_pose(P, R)
    assert_allclose(qt.transform_point(x, a), P + R @ a, rtol=1e-10, atol=1e-8)


@given(pose(), pose())
def test_dual_quaternion_product_composes_poses(p1, p2):
    (P1, R1), (P2, R2) = p1, p2
    x = qt.dual_quaternion_multiply(qt.dual_quaternion_from_pose(P1, R1), qt.dual_quaternion_from_pose(P2, R2))
    P, R = qt.pose_from_dual_quaternion(x)
    assert_allclose(R, R1 @ R2, atol=1e-10)
    assert_allclose(P, P1 + R1 @ P2, atol=1e-8)


@given(pose(), pose())
def test_compound_conjugate_of_product(p1, p2):
    u1 = qt.dual_quaternion_from_pose(*p1)
    u2 = qt.dual_quaternion_from_pose(*p2)
    lhs = qt.dual_quaternion_conjugate(qt.dual_quaternion_multiply(u1, u2))
    rhs = qt.dual_quaternion_multiply(qt.dual_quaternion_conjugate(u2), qt.dual_quaternion_conjugate(u1))
    assert_allclose(lhs, rhs, rtol=1e-10, atol=1e-8)  # Eq. 8, first identity


@given(pose())
def test_eq48_is_the_opposite_sign(pr):
    P, R = pr
    x = qt.dual_quaternion_from_pose(P, R)
    assert_allclose(qt.dual_part_eq48(P, x[:4]), -x[4:], atol=1e-9)


def test_batch_shapes():
    rng = np.random.default_rng(0)
    q = rng.normal(size=(5, 7, 4))
    q /= np.linalg.norm(q, axis=-1, keepdims=True)
    assert qt.rotation_from_quaternion(q).shape == (5, 7, 3, 3)
    assert qt.quaternion_from_rotation(qt.rotation_from_quaternion(q)).shape == (5, 7, 4)
    x = qt.dual_quaternion_from_pose(rng.normal(size=(5, 7, 3)), qt.rotation_from_quaternion(q))
    assert x.shape == (5, 7, 8)


def test_bad_shapes_name_the_argument():
    import pytest

    with pytest.raises(ValueError, match="q must have shape"):
        qt.quaternion_multiply([1, 2, 3], [1, 2, 3, 4])
    with pytest.raises(ValueError, match="angles must have shape"):
        qt.rotation_from_euler([1, 2])
