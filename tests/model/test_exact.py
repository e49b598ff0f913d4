"""Tests of isolator.model.exact: the exact outrigger equations and Eq. 31 (Sec. 3.3, Eqs. 25-27, 31)."""

from __future__ import annotations

import numpy as np
import sympy as sp
from numpy.testing import assert_allclose

from isolator.geometry import load_geometry, paper_table_joints_exact
from isolator.model.exact import X_ORDER, X_SYMBOLS, constraint_forms, leg_equation_exact, symbolic_quadratic_system
from isolator.model.quadratic import leg_hessians, quadratic_system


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
    Qn, Cn = quadratic_system(load_geometry("paper_table"), np.full(6, 160.0))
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
