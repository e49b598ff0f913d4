"""Tests of the exact dual-quaternion model (Sec. 3.3, Eqs. 25-32, 35)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import sympy as sp
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose

from isolator.geometry import load_geometry, paper_table_joints_exact
from isolator.kinematics import leg_lengths
from isolator.ledger import load_registry
from isolator.model import (
    X_ORDER,
    X_SYMBOLS,
    block_match_summary,
    constraint_forms,
    derived_blocks,
    jacobian,
    leg_equation_exact,
    leg_hessians,
    model_verdicts,
    printed_block_structure,
    q_comparison_rows,
    quadratic_system,
    residual,
    structure_comparison,
    symbolic_quadratic_system,
)
from isolator.quaternion import dual_quaternion_from_pose, rotation_from_euler

REGISTRY = Path(__file__).resolve().parents[1] / "config" / "claims.yaml"
TEST_P = (5.0, 15.0, 100.0)
TEST_EULER = (8.0, -5.0, 10.0)


@pytest.fixture(scope="module")
def registry():
    return load_registry(REGISTRY)


@pytest.fixture(scope="module")
def structure():
    return structure_comparison()


def _pose_x(geometry, P, euler_deg):
    R = rotation_from_euler(np.asarray(euler_deg, dtype=float), degrees=True)
    return leg_lengths(geometry, P, R), dual_quaternion_from_pose(P, R)


def test_x_symbols_order():
    assert tuple(str(s) for s in X_SYMBOLS) == X_ORDER
    assert X_ORDER == ("q_r1", "q_r2", "q_r3", "q_r0", "q_d1", "q_d2", "q_d3", "q_d0")


def test_leg_equation_is_quadratic_form_with_symmetric_hessian():
    av = sp.symbols("a_x a_y a_z", real=True)
    bv = sp.symbols("b_x b_y b_z", real=True)
    lv = sp.Symbol("l", positive=True)
    f = leg_equation_exact(av, bv, lv)
    assert sp.Poly(f, *X_SYMBOLS).total_degree() == 2
    H = sp.hessian(f, X_SYMBOLS)
    assert sp.expand(H - H.T) == sp.zeros(8)
    x = sp.Matrix(X_SYMBOLS)
    c = f.subs({s: 0 for s in X_SYMBOLS})
    assert sp.expand(c - (sum(v**2 for v in av) + sum(v**2 for v in bv) - lv**2)) == 0
    assert sp.expand((x.T * H * x)[0] / 2 + c - f) == 0
    # no linear terms
    grad0 = [sp.diff(f, s).subs({t: 0 for t in X_SYMBOLS}) for s in X_SYMBOLS]
    assert all(sp.expand(g) == 0 for g in grad0)


def test_numeric_hessians_equal_symbolic_derivation():
    av = sp.symbols("a_x a_y a_z", real=True)
    bv = sp.symbols("b_x b_y b_z", real=True)
    H = sp.hessian(leg_equation_exact(av, bv, sp.Symbol("l")), X_SYMBOLS)
    Hf = sp.lambdify(av + bv, H, "numpy")
    rng = np.random.default_rng(7)
    a = rng.uniform(-200, 200, size=(6, 3))
    b = rng.uniform(-200, 200, size=(6, 3))
    num = leg_hessians(a, b)
    for i in range(6):
        assert_allclose(num[i], np.asarray(Hf(*a[i], *b[i]), dtype=float), rtol=1e-12, atol=1e-9)


def test_symbolic_system_exact_paper_table_matches_numeric():
    a, b = paper_table_joints_exact()
    lengths = [sp.Rational(160)] * 6
    Q, C = symbolic_quadratic_system(a, b, lengths)
    assert len(Q) == 8 and C.shape == (8, 1)
    for q in Q:
        assert q.shape == (8, 8)
        assert q - q.T == sp.zeros(8)
        assert all(v.is_Rational for v in q)
    Qn, Cn = quadratic_system("paper_table", np.full(6, 160.0))
    assert_allclose(Qn, np.array([np.array(q, dtype=float) for q in Q]), rtol=1e-14, atol=1e-9)
    assert_allclose(Cn, np.array(C, dtype=float).ravel(), rtol=1e-14, atol=1e-9)


def test_symbolic_system_default_length_symbols():
    a, b = paper_table_joints_exact()
    Q, C = symbolic_quadratic_system(a, b)
    assert {str(s) for s in C.free_symbols} == {f"l_{i}" for i in range(1, 7)}
    assert C[6] == -1 and C[7] == 0


def test_eq31_blocks_as_printed():
    (q7, c7), (q8, c8) = constraint_forms()
    assert q7[:4, :4] == 2 * sp.eye(4) and q7[4:, :] == sp.zeros(4, 8) and q7[:4, 4:] == sp.zeros(4)
    assert q8[:4, 4:] == sp.eye(4) and q8[4:, :4] == sp.eye(4)
    assert q8[:4, :4] == sp.zeros(4) and q8[4:, 4:] == sp.zeros(4)
    assert (c7, c8) == (-1, 0)
    x = sp.Matrix(X_SYMBOLS)
    qr, qd = x[:4, 0], x[4:, 0]
    assert sp.expand((x.T * q7 * x)[0] / 2 + c7 - (qr.dot(qr) - 1)) == 0
    assert sp.expand((x.T * q8 * x)[0] / 2 + c8 - qr.dot(qd)) == 0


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
        quadratic_system("paper_table", bad)


def test_quadratic_system_returns_fresh_copy():
    Q1, _ = quadratic_system("paper_table", np.full(6, 160.0))
    Q1[0, 0, 0] = 1e9
    Q2, _ = quadratic_system("paper_table", np.full(6, 160.0))
    assert Q2[0, 0, 0] != 1e9


# --- Eqs. 28-30 as printed vs the derivation ------------------------------------------------


def test_block_order_stated_vs_swapped(structure):
    s = structure["summary"]
    assert s["hessian_symmetric"]
    assert s["qd_qd_block_is_8I"] and not s["qr_qr_block_is_8I"]
    assert s["derived_Q12_antisymmetric"] and s["derived_Q21_equals_Q12_T"] and s["derived_Q22_symmetric"]
    # as printed, Eq. 30 is symmetric and Eq. 29 antisymmetric
    assert s["printed_Q22_symmetric"] and s["printed_Q12_antisymmetric"]
    # with x = (q_d, q_r), Eqs. 28-30 hold except the (2,3)/(3,2) entries of Eq. 30
    assert s["mismatches_swapped_x"] == [("22", 2, 3), ("22", 3, 2)]
    assert len(s["mismatches_stated_x"]) > 40


def test_eq30_entry_23_exact_difference():
    ax, ay, az, bx, by, bz = sp.symbols("a_x a_y a_z b_x b_y b_z", real=True)
    H = sp.hessian(leg_equation_exact((ax, ay, az), (bx, by, bz), 1), X_SYMBOLS)
    der = derived_blocks(H, "swapped_x")["22"]
    printed = printed_block_structure((ax, ay, az), (bx, by, bz))["22"]
    assert sp.expand(der[1, 2] + 4 * (ay * bz + az * by)) == 0
    assert sp.expand(printed[1, 2] - der[1, 2]) == sp.expand(8 * ay * bz)


def test_printed_q412_matches_swapped_order(registry):
    rows = q_comparison_rows("paper_table", registry, ["swapped_x", "stated_x"])
    sw = [r for r in rows if r["reading"] == "swapped_x" and r["block"] in ("Q_412", "Q_422")]
    assert len(sw) == 32 and all(r["match"] for r in sw)
    assert max(r["abs_error"] for r in sw) < 1e-9
    st_ = [r for r in rows if r["reading"] == "stated_x" and r["block"] == "Q_412"]
    # stated x: the cross block is the transpose, i.e. the sign of each nonzero entry flips
    assert sum(not r["match"] for r in st_) == 6
    for r in st_:
        assert_allclose(r["derived_value"], -r["paper_value"], atol=1e-9)


def test_recorded_differences_q522_q622(registry):
    rows = q_comparison_rows("paper_table", registry, ["swapped_x"])
    bad = sorted((r["block"], r["row"], r["col"]) for r in rows if not r["match"] and r["row"] is not None)
    assert bad == [("Q_522", 4, 3), ("Q_622", 3, 4), ("Q_622", 4, 3)]
    for r in rows:
        if (r["block"], r["row"], r["col"]) in bad:
            assert_allclose(abs(r["derived_value"]), 54.72, atol=1e-9)
            assert abs(r["paper_value"]) == 54.8
    unplaced = [r for r in rows if r["row"] is None]
    assert len(unplaced) == 1 and unplaced[0]["paper_value"] == -3020.0


def test_paper_formula_joints_do_not_reproduce_printed_blocks(registry):
    rows = q_comparison_rows("paper_formula", registry, ["swapped_x"])
    assert sum(not r["match"] for r in rows) > 30


def test_no_joint_permutation_needed(registry):
    full = [r for r in block_match_summary("paper_table", registry) if r["matched"] == r["placed"]]
    assert {(r["block"], r["reading"], r["joint"]) for r in full} == {
        ("Q_412", "swapped_x", 4), ("Q_412", "stated_x_eq48", 4),
        ("Q_422", "swapped_x", 4), ("Q_422", "swapped_x_eq48", 4),
        ("Q_512", "swapped_x", 5), ("Q_512", "stated_x_eq48", 5),
        ("Q_612", "swapped_x", 6), ("Q_612", "stated_x_eq48", 6),
    }  # fmt: skip


def test_verdicts(registry):
    vs = {v.id: v for v in model_verdicts(registry, TEST_P, TEST_EULER)}
    assert set(vs) == {"M1", "K5", "K6", "K7", "K8"}
    assert vs["K5"].verdict == "reproduced"
    assert vs["K5"].abs_error <= vs["K5"].tolerance
    assert vs["M1"].verdict == "not_reproduced"
    assert all(vs[k].verdict == "not_reproduced" for k in ("K6", "K7", "K8"))
    only = model_verdicts(registry, TEST_P, TEST_EULER, claim_ids=["M1", "K6"])
    assert [v.id for v in only] == ["M1", "K6"]
    with pytest.raises(ValueError, match="claim_ids"):
        model_verdicts(registry, TEST_P, TEST_EULER, claim_ids=["Z9"])


def test_constant_vector_test_pose(registry):
    g = load_geometry("paper_table")
    lengths, _ = _pose_x(g, TEST_P, TEST_EULER)
    _, C = quadratic_system(g, lengths)
    paper = np.array(registry["claims"][[c["id"] for c in registry["claims"]].index("K5")]["paper_value"]["C"])
    tol = np.array([0.05] * 3 + [0.5] + [0.05] * 2 + [0.5, 0.5])
    assert np.all(np.abs(C - paper) <= tol)
