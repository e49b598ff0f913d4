"""Tests of isolator.singular.exact: exact geometries, J_x^q (Eq. 47) exact and in floating point, Eq. 48's sign."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp
from numpy.testing import assert_allclose

from isolator.kinematics import line_jacobian
from isolator.model.exact import quaternion_multiply_exact
from isolator.quaternion import (
    dual_quaternion_from_pose,
    quaternion_from_rotation,
    rotation_from_euler,
    rotation_from_quaternion,
)
from isolator.singular.exact import (
    DET_RELATION_FACTOR,
    P_SYMBOLS,
    dq_jacobian,
    dq_jacobian_exact,
    dual_quaternions,
    exact_determinant,
    exact_geometry,
    line_jacobian_exact,
    proportional_coordinates,
    rational_unit_quaternion,
)

from .conftest import CONTROL, Q_TEST, random_poses


@pytest.mark.parametrize("name", ["paper_table", "control"])
def test_det_relation_random_poses(name):
    g = exact_geometry(name, control=CONTROL).numeric
    P, q = random_poses(np.random.default_rng(3), 50)
    d8 = np.linalg.det(dq_jacobian(g, dual_quaternions(P, q)))
    d6 = np.linalg.det(line_jacobian(g, P, rotation_from_quaternion(q), "leg"))
    assert_allclose(d8, DET_RELATION_FACTOR * d6, rtol=1e-7, atol=0)


def test_dual_quaternions_match_pose_convention(test_pose):
    P, R = test_pose
    assert_allclose(dual_quaternions(P, quaternion_from_rotation(R)), dual_quaternion_from_pose(P, R), atol=1e-12)


def test_rational_unit_quaternion_is_exactly_unit():
    qf = quaternion_from_rotation(rotation_from_euler([8, -5, 10], degrees=True))
    q = rational_unit_quaternion(qf, 1000)
    assert sum(v * v for v in q) == 1
    assert_allclose([float(v) for v in q], qf, atol=1e-5)


def test_exact_line_jacobian_determinant_equals_the_float_leg_form(table):
    # exact det of the homogeneous rows (moments about the base origin) = det of the "leg" rows at (P, R(q))
    P = [sp.Rational(3), sp.Rational(-7, 2), sp.Rational(101)]
    d = exact_determinant(line_jacobian_exact(table, list(Q_TEST), P), (), table).as_expr()
    R = rotation_from_quaternion(np.array([float(v) for v in Q_TEST]))
    J = line_jacobian(table.numeric, np.array([float(v) for v in P]), R, "leg")
    assert float(d) == pytest.approx(np.linalg.det(J), rel=1e-9)


def test_quaternion_product_of_model_exact_is_the_hamilton_product():
    # the exact Jacobians use isolator.model.exact.quaternion_multiply_exact (one exact product)
    p, r = [sp.Rational(1, 2), 2, -1, 3], [sp.Rational(-1, 3), 1, 4, sp.Rational(1, 7)]
    got = quaternion_multiply_exact(p, r)
    pv, rv = sp.Matrix(p[:3]), sp.Matrix(r[:3])
    v = p[3] * rv + r[3] * pv + pv.cross(rv)
    assert list(got) == [v[0], v[1], v[2], p[3] * r[3] - pv.dot(rv)]


def test_eq48_printed_sign_maps_p_to_minus_p(table, table_position):
    # q_d = -P q_r / 2 (Eq. 48 as printed) is the project's formula at -P
    J = dq_jacobian_exact(table, Q_TEST, [-v for v in P_SYMBOLS])
    d = exact_determinant(J, P_SYMBOLS, table)
    expected = sp.Poly(table_position.poly.as_expr().subs({v: -v for v in P_SYMBOLS}, simultaneous=True), *P_SYMBOLS)
    assert (d - expected).is_zero


def test_proportional_coordinates_of_the_table(table):
    out = proportional_coordinates(table)
    assert "x" in out and sp.Rational(out["x"]) > 0


def test_bad_inputs_raise():
    with pytest.raises(ValueError, match="q must be"):
        rational_unit_quaternion([1, 1, 0, 0])
    with pytest.raises(ValueError, match="variant"):
        exact_geometry("hexapod")
    with pytest.raises(ValueError, match="perturbation_mm"):
        exact_geometry("control", control={"perturbation_mm": 0, "seed": 1})
