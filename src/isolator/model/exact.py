r"""The exact (sympy) form of the outrigger equations of Sec. 3.3 (Eqs. 1, 24-27, 31).

The unknowns and conventions are those of :mod:`isolator.model.quadratic`; :data:`X_SYMBOLS` are
the sympy symbols of ``x`` in :data:`X_ORDER`. The derived Hessians of :func:`leg_equation_exact`
are the specification the numeric :func:`isolator.model.quadratic.leg_hessians` is tested against.

References
----------
Zheng et al. (2023), Symmetry 15, 562, Sec. 3.3 (Eqs. 25-31).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import sympy as sp

__all__ = [
    "X_ORDER",
    "X_SYMBOLS",
    "quaternion_multiply_exact",
    "leg_equation_exact",
    "constraint_forms",
    "symbolic_quadratic_system",
]

X_ORDER = ("q_r1", "q_r2", "q_r3", "q_r0", "q_d1", "q_d2", "q_d3", "q_d0")
X_SYMBOLS: tuple[sp.Symbol, ...] = tuple(sp.symbols(" ".join(X_ORDER), real=True))


def quaternion_multiply_exact(q: Sequence[Any], p: Sequence[Any]) -> sp.Matrix:
    r"""Exact Hamilton product ``q p`` (Eq. 1) of sympy quaternions ``(q1, q2, q3, q0)``.

    Parameters
    ----------
    q, p : sequence of 4 sympy expressions
        Vector part first, scalar last.

    Returns
    -------
    sympy.Matrix, shape (4, 1)

    Notes
    -----
    .. math:: q p = \{q_0 p + p_0 q + q \times p,\; q_0 p_0 - q \cdot p\}

    References
    ----------
    Zheng et al. (2023), Eq. 1.
    """
    q = sp.Matrix(list(q))
    p = sp.Matrix(list(p))
    qv, pv = q[:3, 0], p[:3, 0]
    vec = q[3] * pv + p[3] * qv + qv.cross(pv)
    return sp.Matrix([vec[0], vec[1], vec[2], q[3] * p[3] - qv.dot(pv)])


def _pure(v: Sequence[Any]) -> sp.Matrix:
    v = [sp.sympify(c) for c in v]
    if len(v) != 3:
        raise ValueError(f"joint vectors must have 3 components; got {len(v)}")
    return sp.Matrix([v[0], v[1], v[2], 0])


def _sq(v: sp.Matrix) -> Any:
    return sum((c**2 for c in v), sp.Integer(0))


def leg_equation_exact(a_i: Sequence[Any], b_i: Sequence[Any], l_i: Any) -> sp.Expr:
    r"""Outrigger equation ``f_i(x)`` of Eqs. 25-27, derived with exact quaternion products.

    Parameters
    ----------
    a_i : sequence of 3 sympy expressions
        Platform joint (moving frame), mm.
    b_i : sequence of 3 sympy expressions
        Base joint (static frame), mm.
    l_i : sympy expression
        Leg length, mm (a symbol or a number).

    Returns
    -------
    sympy.Expr
        Expanded polynomial in :data:`X_SYMBOLS` (order ``(q_r, q_d)``, vector parts first),
        quadratic and homogeneous apart from the constant ``|a_i|^2 + |b_i|^2 - l_i^2``.

    Notes
    -----
    With ``w = 2 q_d + q_r [a_i, 0] - [b_i, 0] q_r`` (Eq. 25 times ``q_r`` on the right),

    .. math::
        f_i = |w|^2 - \left(|q_r a_i|^2 - |a_i|^2\right) - \left(|b_i q_r|^2 - |b_i|^2\right) - l_i^2 ,

    i.e. exactly the two terms ``|q_r a_i|^2 = |a_i|^2|q_r|^2`` and ``|b_i q_r|^2 = |b_i|^2|q_r|^2``
    become the constants ``|a_i|^2`` and ``|b_i|^2`` (``|q_r| = 1``). The identities are checked
    exactly before the substitution.

    References
    ----------
    Zheng et al. (2023), Eqs. 25, 26, 27.
    """
    qr = sp.Matrix(X_SYMBOLS[:4])
    qd = sp.Matrix(X_SYMBOLS[4:])
    a = _pure(a_i)
    b = _pure(b_i)
    qa = quaternion_multiply_exact(qr, a)
    bq = quaternion_multiply_exact(b, qr)
    w = 2 * qd + qa - bq
    qr2 = _sq(qr)
    na2, nb2 = _sq(a), _sq(b)
    # exact identities |q a|^2 = |q|^2 |a|^2 (norm multiplicativity, Eq. 10 for quaternions)
    if sp.expand(_sq(qa) - na2 * qr2) != 0 or sp.expand(_sq(bq) - nb2 * qr2) != 0:
        raise AssertionError("quaternion norm identity failed")  # pragma: no cover
    f = _sq(w) - (_sq(qa) - na2) - (_sq(bq) - nb2) - sp.sympify(l_i) ** 2
    return sp.expand(f)


def constraint_forms() -> tuple[tuple[sp.Matrix, Any], tuple[sp.Matrix, Any]]:
    r"""``(Q_7, C_7), (Q_8, C_8)`` of Eq. 31 exactly as printed.

    Returns
    -------
    tuple
        ``Q_7 = diag(2 I, 0)``, ``C_7 = -1`` (``f_7 = |q_r|^2 - 1``) and
        ``Q_8 = [[0, I], [I, 0]]``, ``C_8 = 0`` (``f_8 = q_r \cdot q_d``), for
        ``x = (q_r, q_d)``, vector parts first.

    Notes
    -----
    .. math::
        f_7 = \tfrac12 x^T Q_7 x + C_7 = \|q_r\|^2 - 1, \qquad
        f_8 = \tfrac12 x^T Q_8 x + C_8 = q_r \cdot q_d = \mathrm{Re}(q_d q_r^*)

    References
    ----------
    Zheng et al. (2023), Eqs. 24 and 31.
    """
    eye, zero = sp.eye(4), sp.zeros(4)
    q7 = sp.BlockMatrix([[2 * eye, zero], [zero, zero]]).as_explicit()
    q8 = sp.BlockMatrix([[zero, eye], [eye, zero]]).as_explicit()
    return (sp.Matrix(q7), sp.Integer(-1)), (sp.Matrix(q8), sp.Integer(0))


def symbolic_quadratic_system(
    a: sp.Matrix, b: sp.Matrix, lengths: Sequence[Any] | None = None
) -> tuple[list[sp.Matrix], sp.Matrix]:
    r"""Exact ``(Q_1..Q_8, C)`` of Eqs. 27 and 31 for ``x = (q_r, q_d)``, vector parts first.

    Parameters
    ----------
    a, b : sympy.Matrix, shape (6, 3)
        Exact joints (symbols, Rationals, ``sqrt(3)``/``cos`` forms), mm.
    lengths : sequence of 6 sympy expressions, optional
        Leg lengths; default symbols ``l_1 .. l_6``.

    Returns
    -------
    Q : list of 8 sympy.Matrix, each 8 x 8 symmetric
        ``Q_i`` = Hessian of ``f_i`` (``i = 1..6``), then Eq. 31's ``Q_7``, ``Q_8``.
    C : sympy.Matrix, shape (8, 1)
        ``C_i = |a_i|^2 + |b_i|^2 - l_i^2``, ``C_7 = -1``, ``C_8 = 0``.

    Raises
    ------
    ValueError
        ``a``/``b`` not 6 x 3 or ``lengths`` not of length 6.

    Notes
    -----
    .. math:: f_i(x) = \tfrac12 x^T Q_i x + C_i, \quad Q_i = \nabla^2 f_i, \quad C_i = f_i(0)

    References
    ----------
    Zheng et al. (2023), Eqs. 27, 31, 32.
    """
    a = sp.Matrix(a)
    b = sp.Matrix(b)
    if a.shape != (6, 3) or b.shape != (6, 3):
        raise ValueError(f"a and b must be 6 x 3 sympy matrices; got {a.shape} and {b.shape}")
    if lengths is None:
        lengths = sp.symbols("l_1:7", positive=True)
    lengths = list(lengths)
    if len(lengths) != 6:
        raise ValueError(f"lengths must have 6 entries; got {len(lengths)}")
    Q: list[sp.Matrix] = []
    C: list[Any] = []
    zero = {s: 0 for s in X_SYMBOLS}
    for i in range(6):
        f = leg_equation_exact(a.row(i), b.row(i), lengths[i])
        Q.append(sp.hessian(f, X_SYMBOLS))
        C.append(f.subs(zero))
    (q7, c7), (q8, c8) = constraint_forms()
    Q += [q7, q8]
    C += [c7, c8]
    return Q, sp.Matrix(C)
