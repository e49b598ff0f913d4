"""Tests of isolator.singular.locus: exact loci (Eqs. 49, 50), the det relation, certificates, the grid evaluator."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

from isolator.kinematics import inverse_condition, line_jacobian
from isolator.quaternion import rotation_from_euler
from isolator.singular.exact import (
    P_SYMBOLS,
    Q_SYMBOLS,
    dq_jacobian,
    dq_jacobian_exact,
    dual_quaternions,
    exact_geometry,
)
from isolator.singular.locus import (
    compile_grid_evaluator,
    evaluate_polynomial,
    polynomial_from_json,
    polynomial_row,
    polynomial_to_json,
    position_locus,
    similar_hexagon_certificate,
)
from isolator.singular.margins import exact_random_determinants
from isolator.workspace import quaternion_from_rotvec_deg

from .conftest import Q_TEST


def test_position_relation_exact(table_position, control_position):
    assert table_position.relation_verified and control_position.relation_verified


def test_position_degree_bound(control_position, table_position):
    # the generic control design reaches the bound 3 (all 20 monomials); the table is degenerate
    assert control_position.degree == 3 and control_position.terms == 20
    assert table_position.degree <= 3


def test_orientation_form_homogeneous_octic_with_unit_factor(table_orientation):
    p = table_orientation.poly
    assert p.is_homogeneous and p.total_degree() == 8
    qq = sp.Poly(sum(v * v for v in Q_SYMBOLS), *Q_SYMBOLS)
    assert p.rem(qq).is_zero


def test_position_poly_equals_direct_determinant_exact(table, table_position):
    rng = np.random.default_rng(11)
    for _ in range(3):
        P = [sp.Rational(int(v), 7) for v in rng.integers(-700, 700, 3)]
        direct = dq_jacobian_exact(table, Q_TEST, P).det(method="bareiss")
        assert sp.nsimplify(table_position.poly.eval(dict(zip(P_SYMBOLS, P, strict=True)))) == sp.nsimplify(direct)


def test_orientation_poly_equals_direct_determinant_exact(table, table_orientation):
    rng = np.random.default_rng(12)
    for _ in range(2):
        q = [sp.Rational(int(v), 13) for v in rng.integers(-13, 14, 4)]
        direct = dq_jacobian_exact(table, q, (5, 15, 100)).det(method="bareiss")
        assert table_orientation.poly.eval(dict(zip(Q_SYMBOLS, q, strict=True))) == direct


def test_polynomials_against_float_determinants(table, table_orientation, control_position, control):
    rng = np.random.default_rng(13)
    for lp, eg in ((table_orientation, table), (control_position, control)):
        e, c = polynomial_from_json(polynomial_to_json(lp, eg))
        if lp.kind == "orientation":
            V = rng.normal(size=(20, 4))
            V /= np.linalg.norm(V, axis=1, keepdims=True)
            x = dual_quaternions(np.array([5.0, 15.0, 100.0]), V)
        else:
            V = np.array([0, 0, 100.0]) + rng.normal(0, 30, size=(20, 3))
            x = dual_quaternions(V, np.array([float(v) for v in Q_TEST]))
        direct = np.linalg.det(dq_jacobian(eg.numeric, x))
        scale = evaluate_polynomial(e, c, V, absolute=True)
        assert np.max(np.abs(evaluate_polynomial(e, c, V) - direct) / scale) < 1e-9


def test_untwisted_table_locus_identically_zero_and_checked_numerically(table):
    lp = position_locus(table, (0, 0, 0, 1), "fig12a")
    assert lp.identically_zero
    assert polynomial_row(lp)["degree"] == -1 and polynomial_row(lp)["identically_zero"]
    g = table.numeric
    P = np.array([0, 0, 100.0]) + np.random.default_rng(1).normal(0, 30, size=(20, 3))
    J = dq_jacobian(g, dual_quaternions(P, np.array([0, 0, 0, 1.0])))
    had = np.prod(np.linalg.norm(J, axis=-1), axis=-1)
    assert np.max(np.abs(np.linalg.det(J)) / had) < 1e-12
    s = np.linalg.svd(line_jacobian(g, P, np.eye(3), "unit"), compute_uv=False)
    assert np.all(s[:, -1] / s[:, 0] < 1e-12)


def _pose_pair():
    return np.array([5.0, 15.0, 100.0]), rotation_from_euler([8, -5, 10], degrees=True)


def test_formula_geometry_architecturally_singular():
    eg = exact_geometry("paper_formula")
    cert = similar_hexagon_certificate(eg)
    assert cert["applies"] and cert["factorisation_verified"] and cert["det_M_mu"] == "0" and cert["rank_M_mu"] == 5
    dets = exact_random_determinants(eg, 2, seed=4)
    assert dets["det_line_exact_zero"].all()
    s = np.linalg.svd(line_jacobian(eg.numeric, *_pose_pair(), "unit"), compute_uv=False)
    assert s[-1] / s[0] < 1e-12
    assert inverse_condition(eg.numeric, *_pose_pair())[0] < 1e-12  # scaled rows: singular to rounding too
    assert not similar_hexagon_certificate(exact_geometry("paper_table"))["applies"]


def test_rotvec_grid_evaluator_matches_reference(table_orientation, table):
    e, c = polynomial_from_json(polynomial_to_json(table_orientation, table))
    f = compile_grid_evaluator(e, c, "rotvec_deg")
    X = np.random.default_rng(2).uniform(-60, 60, size=(30, 3))
    V = quaternion_from_rotvec_deg(X)
    scale = evaluate_polynomial(e, c, V, absolute=True)
    assert np.max(np.abs(f.points(X) - evaluate_polynomial(e, c, V)) / scale) < 1e-12


def test_bad_mode_raises():
    with pytest.raises(ValueError, match="mode"):
        compile_grid_evaluator(np.zeros((1, 3), dtype=int), np.ones(1), "spherical")
