"""Tests of the singularity analysis (Sec. 5, Eqs. 47-50): determinant relation, exact loci, grids."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp
from numpy.testing import assert_allclose

from isolator.quaternion import rotation_from_euler, rotation_from_quaternion
from isolator.singularity import (
    DET_RELATION_FACTOR,
    P_SYMBOLS,
    Q_SYMBOLS,
    compile_grid_evaluator,
    dq_jacobian,
    dq_jacobian_exact,
    dual_quaternions,
    evaluate_polynomial,
    exact_determinant,
    exact_geometry,
    exact_random_determinants,
    extract_surface,
    grid_axes,
    line_jacobian_batch,
    orientation_locus,
    polynomial_from_json,
    polynomial_to_json,
    position_locus,
    rational_unit_quaternion,
    sample_surface,
    similar_hexagon_certificate,
)
from isolator.stiffness import line_jacobian

CONTROL = {"perturbation_mm": 1.0, "seed": 20230562}
Q_TEST = (sp.Rational(1, 5), sp.Rational(-2, 5), sp.Rational(2, 5), sp.Rational(4, 5))  # exactly unit


@pytest.fixture(scope="module")
def table():
    return exact_geometry("paper_table")


@pytest.fixture(scope="module")
def control():
    return exact_geometry("control", control=CONTROL)


@pytest.fixture(scope="module")
def table_position(table):
    return position_locus(table, Q_TEST, "t12")


@pytest.fixture(scope="module")
def table_orientation(table):
    return orientation_locus(table, (5, 15, 100), "t13")


@pytest.fixture(scope="module")
def control_position(control):
    return position_locus(control, Q_TEST, "c12")


def _random_poses(rng, n):
    P = np.array([0.0, 0.0, 100.0]) + rng.normal(0, 20, size=(n, 3))
    q = rng.normal(size=(n, 4))
    return P, q / np.linalg.norm(q, axis=1, keepdims=True)


@pytest.mark.parametrize("name", ["paper_table", "control"])
def test_det_relation_random_poses(name):
    g = exact_geometry(name, control=CONTROL).numeric
    P, q = _random_poses(np.random.default_rng(3), 50)
    d8 = np.linalg.det(dq_jacobian(g, dual_quaternions(P, q)))
    d6 = np.linalg.det(line_jacobian_batch(g, P, rotation_from_quaternion(q), normalised=False))
    assert_allclose(d8, DET_RELATION_FACTOR * d6, rtol=1e-7, atol=0)


def test_line_jacobian_batch_matches_stiffness(test_pose):
    g = exact_geometry("paper_table").numeric
    P, R = test_pose
    for norm in (True, False):
        assert_allclose(line_jacobian_batch(g, P, R, norm), line_jacobian(g, P, R, norm), rtol=1e-13, atol=1e-12)


def test_dual_quaternions_match_pose_convention(test_pose):
    from isolator.quaternion import dual_quaternion_from_pose, quaternion_from_rotation

    P, R = test_pose
    assert_allclose(dual_quaternions(P, quaternion_from_rotation(R)), dual_quaternion_from_pose(P, R), atol=1e-12)


def test_rational_unit_quaternion_is_exactly_unit():
    from isolator.quaternion import quaternion_from_rotation

    qf = quaternion_from_rotation(rotation_from_euler([8, -5, 10], degrees=True))
    q = rational_unit_quaternion(qf, 1000)
    assert sum(v * v for v in q) == 1
    assert_allclose([float(v) for v in q], qf, atol=1e-5)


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
    g = table.numeric
    P = np.array([0, 0, 100.0]) + np.random.default_rng(1).normal(0, 30, size=(20, 3))
    J = dq_jacobian(g, dual_quaternions(P, np.array([0, 0, 0, 1.0])))
    had = np.prod(np.linalg.norm(J, axis=-1), axis=-1)
    assert np.max(np.abs(np.linalg.det(J)) / had) < 1e-12
    s = np.linalg.svd(line_jacobian_batch(g, P, np.eye(3)), compute_uv=False)
    assert np.all(s[:, -1] / s[:, 0] < 1e-12)


def test_formula_geometry_architecturally_singular():
    eg = exact_geometry("paper_formula")
    cert = similar_hexagon_certificate(eg)
    assert cert["applies"] and cert["factorisation_verified"] and cert["det_M_mu"] == "0" and cert["rank_M_mu"] == 5
    dets = exact_random_determinants(eg, 2, seed=4)
    assert dets["det_line_exact_zero"].all()
    s = np.linalg.svd(line_jacobian_batch(eg.numeric, *_pose_pair()), compute_uv=False)
    assert s[-1] / s[0] < 1e-12
    assert not similar_hexagon_certificate(exact_geometry("paper_table"))["applies"]


def _pose_pair():
    return np.array([5.0, 15.0, 100.0]), rotation_from_euler([8, -5, 10], degrees=True)


def test_eq48_printed_sign_maps_p_to_minus_p(table, table_position):
    # q_d = -P q_r / 2 (Eq. 48 as printed) is the project's formula at -P
    J = dq_jacobian_exact(table, Q_TEST, [-v for v in P_SYMBOLS])
    d = exact_determinant(J, P_SYMBOLS, table)
    expected = sp.Poly(table_position.poly.as_expr().subs({v: -v for v in P_SYMBOLS}, simultaneous=True), *P_SYMBOLS)
    assert (d - expected).is_zero


def test_marching_cubes_recovers_sphere():
    # x^2 + y^2 + z^2 - 0.6^2
    e = np.array([[2, 0, 0], [0, 2, 0], [0, 0, 2], [0, 0, 0]])
    c = np.array([1.0, 1.0, 1.0, -0.36])
    axes = grid_axes({"x": [-1, 1], "y": [-1, 1], "z": [-1, 1]}, 41)
    f = compile_grid_evaluator(e, c, "position")
    vals = f(*axes)
    X = np.stack(np.meshgrid(*axes, indexing="ij"), -1)
    assert_allclose(vals, evaluate_polynomial(e, c, X), rtol=1e-12, atol=1e-12)
    verts, faces, status = extract_surface(vals, axes)
    assert status == "surface" and len(faces) > 100
    assert_allclose(np.linalg.norm(verts, axis=1), 0.6, atol=0.01)
    _, _, status = extract_surface(vals + 10.0, axes)
    assert status == "no_real_zero_in_box"


def test_rotvec_grid_evaluator_matches_reference(table_orientation, table):
    from isolator.singularity import quaternion_from_rotvec_deg

    e, c = polynomial_from_json(polynomial_to_json(table_orientation, table))
    f = compile_grid_evaluator(e, c, "rotvec_deg")
    X = np.random.default_rng(2).uniform(-60, 60, size=(30, 3))
    V = quaternion_from_rotvec_deg(X)
    scale = evaluate_polynomial(e, c, V, absolute=True)
    assert np.max(np.abs(f.points(X) - evaluate_polynomial(e, c, V)) / scale) < 1e-12


def test_fig12_case_end_to_end_low_resolution(table, table_position):
    js = polynomial_to_json(table_position, table)
    res = sample_surface(js, table.numeric, {"x": [-150, 150], "y": [-150, 150], "z": [0, 250]}, 24, "position", 40, 0)
    assert res["check_max_rel_error"] < 1e-9
    assert res["status"] in ("surface", "no_real_zero_in_box")
    if res["status"] == "surface":
        e, c = polynomial_from_json(js)
        v = evaluate_polynomial(e, c, res["vertices"])
        assert np.max(np.abs(v)) < 0.05 * np.max(np.abs(evaluate_polynomial(e, c, np.stack(np.meshgrid(*grid_axes(
            {"x": [-150, 150], "y": [-150, 150], "z": [0, 250]}, 24), indexing="ij"), -1).reshape(-1, 3))))
    zero = polynomial_to_json(position_locus(table, (0, 0, 0, 1), "fig12a"), table)
    assert sample_surface(zero, table.numeric, {"x": [-1, 1], "y": [-1, 1], "z": [0, 2]}, 8, "position")["status"] == "identically_zero"


def test_bad_inputs_raise():
    with pytest.raises(ValueError, match="q must be"):
        rational_unit_quaternion([1, 1, 0, 0])
    with pytest.raises(ValueError, match="mode"):
        compile_grid_evaluator(np.zeros((1, 3), dtype=int), np.ones(1), "spherical")
    with pytest.raises(ValueError, match="variant"):
        exact_geometry("hexapod")
