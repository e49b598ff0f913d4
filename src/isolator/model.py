r"""The exact dual-quaternion forward-kinematics model of Sec. 3.3 (Eqs. 25-32, 35).

Conventions
-----------
* Unknowns ``x = (q_r1, q_r2, q_r3, q_r0, q_d1, q_d2, q_d3, q_d0)``: real part ``q_r`` then dual
  part ``q_d``, each quaternion **vector part first, scalar last** (the paper's stated ``x``,
  Eq. 27). :data:`X_SYMBOLS` are the matching sympy symbols.
* Dual-part sign: ``q_d = P q_r / 2`` (``P = 2 q_d q_r*``), the expansion of Eq. 21; see
  :mod:`isolator.quaternion`.
* Joints ``a_i`` (platform frame) and ``b_i`` (base frame) in mm, leg lengths ``l_i`` in mm.
* Every quadratic form is ``f_i(x) = x^T Q_i x / 2 + C_i`` with ``Q_i`` the **symmetric Hessian**
  of ``f_i`` (Eq. 27), so ``J(x)`` with rows ``x^T Q_i`` (Eq. 35) is the true derivative.

Derivation (what becomes a constant)
------------------------------------
Multiplying the closure equation (Eq. 25) on the right by ``q_r`` and using ``q_r* q_r = 1``,

.. math:: l_i [e_i, 0]\, q_r = 2 q_d + q_r [a_i, 0] - [b_i, 0]\, q_r ,

and the squared norm of both sides (``|e_i| = 1``, ``|q_r| = 1``) gives

.. math::
    l_i^2 = 4|q_d|^2 + |q_r a_i|^2 + |b_i q_r|^2 + 4\, q_d\cdot(q_r a_i) - 4\, q_d\cdot(b_i q_r)
            - 2\, (q_r a_i)\cdot(b_i q_r).

The two quartic-looking terms are exactly ``|q_r a_i|^2 = |a_i|^2 |q_r|^2`` and
``|b_i q_r|^2 = |b_i|^2 |q_r|^2``; with ``|q_r| = 1`` they are replaced by the constants
``|a_i|^2`` and ``|b_i|^2`` (as the paper does: ``C_i = |a_i|^2 + |b_i|^2 - l_i^2``). Nothing
else is dropped: the remaining terms are homogeneous quadratics in ``x``. With
``M_i = R(a_i) - L(b_i)`` (``R(a)``: right multiplication by ``[a, 0]``, ``L(b)``: left
multiplication by ``[b, 0]``, both antisymmetric 4x4) the Hessian in the stated order
``x = (q_r, q_d)`` is

.. math::
    Q_i = \begin{bmatrix} 4 R(a_i) L(b_i) & 4 M_i^T \\ 4 M_i & 8 I \end{bmatrix}

(``R(a)`` and ``L(b)`` commute, so ``R(a) L(b)`` is symmetric). The ``8 I`` block is the
``q_d``-``q_d`` block, i.e. the *second* diagonal block for the stated ``x``; Eq. 28 puts it
first, which is the ordering ``(q_d, q_r)``. See :func:`structure_comparison`.

References
----------
Zheng et al. (2023), Symmetry 15, 562, Sec. 3.3 (Eqs. 25-31) and Sec. 3.4 (Eqs. 32, 35).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from functools import lru_cache
from typing import Any

import numpy as np
import sympy as sp
from numpy.typing import ArrayLike, NDArray

from .geometry import Geometry, load_geometry
from .ledger import Verdict

FloatArray = NDArray[np.float64]

__all__ = [
    "X_SYMBOLS",
    "X_ORDER",
    "quaternion_multiply_exact",
    "leg_equation_exact",
    "symbolic_quadratic_system",
    "constraint_forms",
    "leg_hessians",
    "quadratic_system",
    "residual",
    "jacobian",
    "printed_block_q12",
    "printed_block_q22",
    "printed_block_structure",
    "derived_blocks",
    "structure_comparison",
    "printed_numeric_entries",
    "q_comparison_rows",
    "block_match_summary",
    "constant_vector",
    "model_verdicts",
    "READINGS",
]

X_ORDER = ("q_r1", "q_r2", "q_r3", "q_r0", "q_d1", "q_d2", "q_d3", "q_d0")
X_SYMBOLS: tuple[sp.Symbol, ...] = tuple(sp.symbols(" ".join(X_ORDER), real=True))


# ---------------------------------------------------------------------------------------------
# exact quaternion algebra (vector part first, scalar last)
# ---------------------------------------------------------------------------------------------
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


# ---------------------------------------------------------------------------------------------
# numeric model
# ---------------------------------------------------------------------------------------------
def _skew(v: FloatArray) -> FloatArray:
    out = np.zeros(v.shape[:-1] + (3, 3))
    out[..., 0, 1], out[..., 0, 2] = -v[..., 2], v[..., 1]
    out[..., 1, 0], out[..., 1, 2] = v[..., 2], -v[..., 0]
    out[..., 2, 0], out[..., 2, 1] = -v[..., 1], v[..., 0]
    return out


def _left_matrix(b: FloatArray) -> FloatArray:
    """``L(b)`` with ``[b, 0] q = L(b) q`` (vector-first quaternions), shape (..., 4, 4)."""
    out = np.zeros(b.shape[:-1] + (4, 4))
    out[..., :3, :3] = _skew(b)
    out[..., :3, 3] = b
    out[..., 3, :3] = -b
    return out


def _right_matrix(a: FloatArray) -> FloatArray:
    """``R(a)`` with ``q [a, 0] = R(a) q`` (vector-first quaternions), shape (..., 4, 4)."""
    out = np.zeros(a.shape[:-1] + (4, 4))
    out[..., :3, :3] = -_skew(a)
    out[..., :3, 3] = a
    out[..., 3, :3] = -a
    return out


def leg_hessians(a: ArrayLike, b: ArrayLike) -> FloatArray:
    r"""Numeric Hessians ``Q_1..Q_n`` of the outrigger equations from closed-form blocks.

    Parameters
    ----------
    a, b : array_like, shape (n, 3)
        Platform and base joints, mm.

    Returns
    -------
    ndarray, shape (n, 8, 8)
        Symmetric ``Q_i`` for ``x = (q_r, q_d)``, vector parts first.

    Notes
    -----
    .. math::
        Q_i = \begin{bmatrix} 4 R(a_i) L(b_i) & 4 M_i^T \\ 4 M_i & 8 I \end{bmatrix}, \quad
        M_i = R(a_i) - L(b_i)

    with ``q [a, 0] = R(a) q`` and ``[b, 0] q = L(b) q``. Equal to the Hessian of
    :func:`leg_equation_exact` (checked exactly in the tests).

    References
    ----------
    Zheng et al. (2023), Eqs. 26-30.
    """
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    if a.ndim != 2 or a.shape[-1] != 3 or a.shape != b.shape:
        raise ValueError(f"a and b must both have shape (n, 3); got {a.shape} and {b.shape}")
    Ra, Lb = _right_matrix(a), _left_matrix(b)
    M = Ra - Lb
    out = np.zeros((a.shape[0], 8, 8))
    out[:, :4, :4] = 4.0 * Ra @ Lb
    out[:, :4, 4:] = 4.0 * np.swapaxes(M, -1, -2)
    out[:, 4:, :4] = 4.0 * M
    out[:, 4:, 4:] = 8.0 * np.eye(4)
    return out


@lru_cache(maxsize=64)
def _cached_q(a_bytes: bytes, b_bytes: bytes) -> FloatArray:
    a = np.frombuffer(a_bytes, dtype=np.float64).reshape(6, 3)
    b = np.frombuffer(b_bytes, dtype=np.float64).reshape(6, 3)
    q = np.zeros((8, 8, 8))
    q[:6] = leg_hessians(a, b)
    q[6, :4, :4] = 2.0 * np.eye(4)
    q[7, :4, 4:] = np.eye(4)
    q[7, 4:, :4] = np.eye(4)
    q.setflags(write=False)
    return q


def quadratic_system(geometry: Geometry | str, lengths: ArrayLike) -> tuple[FloatArray, FloatArray]:
    r"""Numeric ``(Q, C)`` of Eq. 32 for a geometry and six leg lengths.

    Parameters
    ----------
    geometry : Geometry or str
        Joints ``a_i``, ``b_i`` (mm); a variant name is passed to
        :func:`isolator.geometry.load_geometry`.
    lengths : array_like, shape (6,)
        Leg lengths ``l_i``, mm, finite and positive.

    Returns
    -------
    Q : ndarray, shape (8, 8, 8)
        ``Q[i]`` symmetric, for ``x = (q_r1, q_r2, q_r3, q_r0, q_d1, q_d2, q_d3, q_d0)``.
        ``Q`` depends only on the joints and is cached per geometry (a fresh copy is returned).
    C : ndarray, shape (8,)
        ``C_i = |a_i|^2 + |b_i|^2 - l_i^2``, ``C_7 = -1``, ``C_8 = 0``.

    Raises
    ------
    ValueError
        ``lengths`` of the wrong shape, not finite or not positive.

    Notes
    -----
    .. math:: f(x) = \tfrac12 x^T Q x + C

    References
    ----------
    Zheng et al. (2023), Eqs. 27, 31, 32.
    """
    g = load_geometry(geometry)
    lengths = np.asarray(lengths, dtype=float)
    if lengths.shape != (6,):
        raise ValueError(f"lengths must have shape (6,) in mm; got {lengths.shape}")
    if not np.all(np.isfinite(lengths)) or np.any(lengths <= 0):
        raise ValueError(f"lengths must be finite and positive (mm); got {lengths.tolist()}")
    a = np.ascontiguousarray(g.a, dtype=np.float64)
    b = np.ascontiguousarray(g.b, dtype=np.float64)
    Q = _cached_q(a.tobytes(), b.tobytes()).copy()
    C = np.empty(8)
    C[:6] = np.sum(a * a, axis=1) + np.sum(b * b, axis=1) - lengths**2
    C[6], C[7] = -1.0, 0.0
    return Q, C


def _check_qc(Q: ArrayLike, x: ArrayLike) -> tuple[FloatArray, FloatArray]:
    Q = np.asarray(Q, dtype=float)
    x = np.asarray(x, dtype=float)
    if Q.ndim != 3 or Q.shape[1:] != (8, 8):
        raise ValueError(f"Q must have shape (m, 8, 8); got {Q.shape}")
    if x.shape[-1:] != (8,):
        raise ValueError(
            f"x must have shape (..., 8) ordered (q_r1, q_r2, q_r3, q_r0, q_d1, q_d2, q_d3, q_d0); got {x.shape}"
        )
    return Q, x


def residual(Q: ArrayLike, C: ArrayLike, x: ArrayLike) -> FloatArray:
    r"""Residual ``f(x) = x^T Q x / 2 + C`` of Eq. 32.

    Parameters
    ----------
    Q : array_like, shape (m, 8, 8)
        Quadratic forms (:func:`quadratic_system`).
    C : array_like, shape (m,)
        Constants.
    x : array_like, shape (..., 8)
        ``(q_r1, q_r2, q_r3, q_r0, q_d1, q_d2, q_d3, q_d0)``, vector parts first.

    Returns
    -------
    ndarray, shape (..., m)

    Notes
    -----
    .. math:: f_i(x) = \tfrac12 x^T Q_i x + C_i

    References
    ----------
    Zheng et al. (2023), Eqs. 27, 31, 32.
    """
    Q, x = _check_qc(Q, x)
    C = np.asarray(C, dtype=float)
    if C.shape != Q.shape[:1]:
        raise ValueError(f"C must have shape ({Q.shape[0]},); got {C.shape}")
    return 0.5 * np.einsum("...j,ijk,...k->...i", x, Q, x) + C


def jacobian(Q: ArrayLike, x: ArrayLike) -> FloatArray:
    r"""Jacobian ``J_x^q(x)`` of Eq. 35: row ``i`` is ``x^T Q_i``.

    Parameters
    ----------
    Q : array_like, shape (m, 8, 8)
        Symmetric quadratic forms (then ``J`` is the exact derivative of :func:`residual`).
    x : array_like, shape (..., 8)
        ``(q_r1, q_r2, q_r3, q_r0, q_d1, q_d2, q_d3, q_d0)``, vector parts first.

    Returns
    -------
    ndarray, shape (..., m, 8)

    Notes
    -----
    .. math:: J_x^q = \frac{\partial f}{\partial x} = x^T Q, \quad (J)_{ik} = \sum_j x_j (Q_i)_{jk}

    References
    ----------
    Zheng et al. (2023), Eq. 35.
    """
    Q, x = _check_qc(Q, x)
    return np.einsum("...j,ijk->...ik", x, Q)


# ---------------------------------------------------------------------------------------------
# Eqs. 28-30 exactly as printed
# ---------------------------------------------------------------------------------------------
def printed_block_q12(a_i: Sequence[Any], b_i: Sequence[Any]) -> sp.Matrix:
    r"""``Q_i12 = Q_i21^T`` exactly as printed in Eq. 29 (``A_i = a_i + b_i``, ``B_i = a_i - b_i``).

    Parameters
    ----------
    a_i, b_i : sequence of 3 sympy expressions
        Joints, mm.

    Returns
    -------
    sympy.Matrix, shape (4, 4)

    Notes
    -----
    .. math::
        Q_{i12} = 4\begin{bmatrix} 0 & A_z & -A_y & B_x\\ -A_z & 0 & A_x & B_y\\
        A_y & -A_x & 0 & B_z\\ -B_x & -B_y & -B_z & 0 \end{bmatrix}

    References
    ----------
    Zheng et al. (2023), Eq. 29.
    """
    ax, ay, az = (sp.sympify(v) for v in a_i)
    bx, by, bz = (sp.sympify(v) for v in b_i)
    Ax, Ay, Az = ax + bx, ay + by, az + bz
    Bx, By, Bz = ax - bx, ay - by, az - bz
    return sp.Matrix(
        [
            [0, 4 * Az, -4 * Ay, 4 * Bx],
            [-4 * Az, 0, 4 * Ax, 4 * By],
            [4 * Ay, -4 * Ax, 0, 4 * Bz],
            [-4 * Bx, -4 * By, -4 * Bz, 0],
        ]
    )


def printed_block_q22(a_i: Sequence[Any], b_i: Sequence[Any]) -> sp.Matrix:
    r"""``Q_i22`` exactly as printed in Eq. 30.

    The printed entries (1,2) and (2,1) read ``-4(a_iy b_ix + a b_ixiy)``; the garbled
    ``a b_ixiy`` is read as ``a_ix b_iy`` (the only reading that makes the pattern of entries
    (1,3) and (2,3) of the same matrix). Entries (2,3) and (3,2) are kept as printed,
    ``-4(a_iz b_iy - a_iy b_iz)``.

    Parameters
    ----------
    a_i, b_i : sequence of 3 sympy expressions
        Joints, mm.

    Returns
    -------
    sympy.Matrix, shape (4, 4)

    Notes
    -----
    .. math::
        Q_{i22} = \begin{bmatrix}
        4a\cdot b - 8a_xb_x & -4(a_yb_x + a_xb_y) & -4(a_zb_x + a_xb_z) & 4(a_zb_y - a_yb_z)\\
        -4(a_yb_x + a_xb_y) & 4a\cdot b - 8a_yb_y & -4(a_zb_y - a_yb_z) & 4(a_xb_z - a_zb_x)\\
        -4(a_zb_x + a_xb_z) & -4(a_zb_y - a_yb_z) & 4a\cdot b - 8a_zb_z & 4(a_yb_x - a_xb_y)\\
        4(a_zb_y - a_yb_z) & 4(a_xb_z - a_zb_x) & 4(a_yb_x - a_xb_y) & -4a\cdot b \end{bmatrix}

    References
    ----------
    Zheng et al. (2023), Eq. 30.
    """
    ax, ay, az = (sp.sympify(v) for v in a_i)
    bx, by, bz = (sp.sympify(v) for v in b_i)
    ab = ax * bx + ay * by + az * bz
    return sp.Matrix(
        [
            [4 * ab - 8 * ax * bx, -4 * (ay * bx + ax * by), -4 * (az * bx + ax * bz), 4 * (az * by - ay * bz)],
            [-4 * (ay * bx + ax * by), 4 * ab - 8 * ay * by, -4 * (az * by - ay * bz), 4 * (ax * bz - az * bx)],
            [-4 * (az * bx + ax * bz), -4 * (az * by - ay * bz), 4 * ab - 8 * az * bz, 4 * (ay * bx - ax * by)],
            [4 * (az * by - ay * bz), 4 * (ax * bz - az * bx), 4 * (ay * bx - ax * by), -4 * ab],
        ]
    )


def printed_block_structure(a_i: Sequence[Any], b_i: Sequence[Any]) -> dict[str, sp.Matrix]:
    r"""The blocks of Eq. 28 as printed: ``Q_i11 = 8E``, ``Q_i12`` (Eq. 29), ``Q_i21 = Q_i12^T``,
    ``Q_i22`` (Eq. 30), and the assembled 8 x 8 ``Q_i``.

    Parameters
    ----------
    a_i, b_i : sequence of 3 sympy expressions
        Joints, mm.

    Returns
    -------
    dict
        Keys ``"11", "12", "21", "22", "Q"``.

    Notes
    -----
    .. math:: Q_i = \begin{bmatrix} Q_{i11} & Q_{i12}\\ Q_{i21} & Q_{i22}\end{bmatrix}, \quad
        Q_{i11} = 8E^{4\times4}, \quad Q_{i21} = Q_{i12}^T

    References
    ----------
    Zheng et al. (2023), Eqs. 28-30.
    """
    q11 = 8 * sp.eye(4)
    q12 = printed_block_q12(a_i, b_i)
    q22 = printed_block_q22(a_i, b_i)
    q21 = q12.T
    full = sp.Matrix(sp.BlockMatrix([[q11, q12], [q21, q22]]).as_explicit())
    return {"11": q11, "12": q12, "21": q21, "22": q22, "Q": full}


READINGS: dict[str, str] = {
    "stated_x": "Hessian blocks for the stated x = (q_r, q_d): block 11 = q_r-q_r, block 12 = rows q_r, cols q_d",
    "swapped_x": "Hessian blocks for x = (q_d, q_r): block 11 = q_d-q_d, block 12 = rows q_d, cols q_r",
    "swapped_x_eq48": "as swapped_x with the Eq. 48 dual-part sign (q_d -> -q_d): cross blocks negated",
    "swapped_x_half": "as swapped_x for f = x^T Q x (no 1/2): all entries halved",
    "stated_x_eq48": "as stated_x with the Eq. 48 dual-part sign (q_d -> -q_d): cross blocks negated",
}


def derived_blocks(Q_i: Any, reading: str = "swapped_x") -> dict[str, Any]:
    """Split a derived 8 x 8 Hessian (order ``x = (q_r, q_d)``) into Eq. 28's blocks under a reading.

    Parameters
    ----------
    Q_i : sympy.Matrix or ndarray, shape (8, 8)
        Hessian for ``x = (q_r1, q_r2, q_r3, q_r0, q_d1, q_d2, q_d3, q_d0)``.
    reading : str
        One of :data:`READINGS`.

    Returns
    -------
    dict
        Keys ``"11", "12", "21", "22"``, 4 x 4 blocks of the same type as ``Q_i``.

    References
    ----------
    Zheng et al. (2023), Eq. 28.
    """
    if reading not in READINGS:
        raise ValueError(f"reading must be one of {', '.join(READINGS)}; got {reading!r}")
    is_sym = isinstance(Q_i, sp.MatrixBase)
    M = Q_i if is_sym else np.asarray(Q_i, dtype=float)

    def blk(r: int, c: int) -> Any:
        sub = M[4 * r : 4 * r + 4, 4 * c : 4 * c + 4]
        return sp.Matrix(sub) if is_sym else np.array(sub)

    rr, rd, dr, dd = blk(0, 0), blk(0, 1), blk(1, 0), blk(1, 1)
    if reading.startswith("stated_x"):
        out = {"11": rr, "12": rd, "21": dr, "22": dd}
    else:
        out = {"11": dd, "12": dr, "21": rd, "22": rr}
    if reading.endswith("eq48"):
        out["12"], out["21"] = -out["12"], -out["21"]
    if reading.endswith("half"):
        out = {k: v / 2 for k, v in out.items()}
    return out


def structure_comparison() -> dict[str, Any]:
    r"""Compare Eqs. 28-30 as printed with the exact derivation, for symbolic ``a_i``, ``b_i``.

    Returns
    -------
    dict
        ``entries``: one row per entry of blocks 11, 12, 22 and reading (``stated_x``,
        ``swapped_x``) with ``printed``, ``derived``, ``difference`` (exact, expanded) and
        ``match``; ``summary``: exact booleans (derived blocks antisymmetric/symmetric, printed
        Q_i22 symmetric, which reading matches all entries, the mismatching entries).

    Notes
    -----
    All comparisons are exact polynomial identities in the symbols
    ``a_x, a_y, a_z, b_x, b_y, b_z`` (``sympy.expand(printed - derived) == 0``).

    References
    ----------
    Zheng et al. (2023), Eqs. 26-30.
    """
    av = sp.symbols("a_x a_y a_z", real=True)
    bv = sp.symbols("b_x b_y b_z", real=True)
    f = leg_equation_exact(av, bv, sp.Symbol("l", positive=True))
    H = sp.hessian(f, X_SYMBOLS)
    printed = printed_block_structure(av, bv)
    entries = []
    mism: dict[str, list[tuple[str, int, int]]] = {}
    for reading in ("stated_x", "swapped_x"):
        der = derived_blocks(H, reading)
        mism[reading] = []
        for blk in ("11", "12", "21", "22"):
            for r in range(4):
                for c in range(4):
                    p, d = printed[blk][r, c], der[blk][r, c]
                    diff = sp.expand(p - d)
                    ok = diff == 0
                    if not ok:
                        mism[reading].append((blk, r + 1, c + 1))
                    entries.append(
                        {
                            "reading": reading,
                            "block": f"Q_i{blk}",
                            "row": r + 1,
                            "col": c + 1,
                            "printed": str(p),
                            "derived": str(d),
                            "difference": str(diff),
                            "match": bool(ok),
                        }
                    )
    der = derived_blocks(H, "swapped_x")
    summary = {
        "hessian_symmetric": sp.expand(H - H.T) == sp.zeros(8),
        "qd_qd_block_is_8I": sp.expand(H[4:, 4:] - 8 * sp.eye(4)) == sp.zeros(4),
        "qr_qr_block_is_8I": sp.expand(H[:4, :4] - 8 * sp.eye(4)) == sp.zeros(4),
        "derived_Q12_antisymmetric": sp.expand(der["12"] + der["12"].T) == sp.zeros(4),
        "derived_Q21_equals_Q12_T": sp.expand(der["21"] - der["12"].T) == sp.zeros(4),
        "derived_Q22_symmetric": sp.expand(der["22"] - der["22"].T) == sp.zeros(4),
        "printed_Q22_symmetric": sp.expand(printed["22"] - printed["22"].T) == sp.zeros(4),
        "printed_Q12_antisymmetric": sp.expand(printed["12"] + printed["12"].T) == sp.zeros(4),
        "mismatches_stated_x": mism["stated_x"],
        "mismatches_swapped_x": mism["swapped_x"],
        "derived_Q22_23": str(der["22"][1, 2]),
        "printed_Q22_23": str(printed["22"][1, 2]),
    }
    return {"entries": entries, "summary": summary}


# ---------------------------------------------------------------------------------------------
# Sec. 4.3 numeric blocks
# ---------------------------------------------------------------------------------------------
def _half_unit(value: Any) -> float:
    """Half a unit in the last printed digit of ``value`` (int -> 0.5, 460.8 -> 0.05)."""
    if isinstance(value, (int, np.integer)) or float(value).is_integer() and "." not in repr(value):
        return 0.5
    text = repr(float(value))
    if "e" in text or "E" in text:  # pragma: no cover - the paper prints no exponents here
        raise ValueError(f"cannot infer printed precision of {value!r}")
    decimals = len(text.split(".")[1])
    return 0.5 * 10.0 ** (-decimals)


def _parse_printed(text: str) -> list[list[float]]:
    import ast

    rows = ast.literal_eval(text)
    return [list(r) for r in rows]


def printed_numeric_entries(registry: Mapping[str, Any]) -> list[dict[str, Any]]:
    """Entries of the Sec. 4.3 blocks (claims K6, K7, K8) with their placement in a 4 x 4 block.

    Parameters
    ----------
    registry : mapping
        The claims registry (``claims`` list), as from :func:`isolator.ledger.load_registry`.

    Returns
    -------
    list of dict
        ``claim, block (e.g. "Q_412"), joint (1-based), part ("12"/"22"), row, col (1-based),
        paper_value, tolerance, placement`` where ``placement`` is ``"as_printed"`` or, for the
        malformed ``Q_522``, how the entry was placed. ``row``/``col`` are ``None`` for an entry
        whose position cannot be determined.

    Notes
    -----
    ``Q_522`` is printed as rows of 3, 3, 3, 3 entries and a lone ``-73429`` (13 numbers for 16
    places). Rows 1, 3, 4 of the print are read as the first three entries of rows 1, 3, 4 and the
    lone number as entry (4,4); row 2's first two numbers as (2,1), (2,2). Row 2's third number
    (``-3020``) cannot be placed: at position (2,3) it would contradict (3,2) = 1332 printed in the
    symmetric matrix, and -3020 is the magnitude the fourth column shows in ``Q_622``. It is
    reported with ``row = col = None``. Entries (1,4), (2,3), (2,4), (3,4) are not printed.

    References
    ----------
    Zheng et al. (2023), Sec. 4.3.
    """
    claims = {c["id"]: c for c in registry["claims"]}
    out: list[dict[str, Any]] = []

    def add(claim: str, block: str, rows: list[list[Any]], placement: str) -> None:
        joint, part = int(block[2]), block[3:]
        for r, row in enumerate(rows):
            for c, v in enumerate(row):
                out.append(
                    {
                        "claim": claim,
                        "block": block,
                        "joint": joint,
                        "part": part,
                        "row": r + 1,
                        "col": c + 1,
                        "paper_value": float(v),
                        "tolerance": _half_unit(v),
                        "placement": placement,
                    }
                )

    for cid, blocks in (("K6", ("Q_412", "Q_422")), ("K7", ("Q_512",)), ("K8", ("Q_612", "Q_622"))):
        pv = claims[cid]["paper_value"]
        for blk in blocks:
            add(cid, blk, pv[blk], "as_printed")
    rows = _parse_printed(claims["K7"]["paper_value"]["Q_522_as_printed"])
    if [len(r) for r in rows] != [3, 3, 3, 3, 1]:
        raise ValueError(f"unexpected layout of Q_522 as printed: {rows}")
    placed = [
        (1, 1, rows[0][0]), (1, 2, rows[0][1]), (1, 3, rows[0][2]),
        (2, 1, rows[1][0]), (2, 2, rows[1][1]),
        (3, 1, rows[2][0]), (3, 2, rows[2][1]), (3, 3, rows[2][2]),
        (4, 1, rows[3][0]), (4, 2, rows[3][1]), (4, 3, rows[3][2]),
        (4, 4, rows[4][0]),
    ]  # fmt: skip
    for r, c, v in placed:
        out.append(
            {
                "claim": "K7", "block": "Q_522", "joint": 5, "part": "22", "row": r, "col": c,
                "paper_value": float(v), "tolerance": _half_unit(v),
                "placement": "malformed print: row-wise, first entries of each printed row",
            }
        )  # fmt: skip
    out.append(
        {
            "claim": "K7", "block": "Q_522", "joint": 5, "part": "22", "row": None, "col": None,
            "paper_value": float(rows[1][2]), "tolerance": _half_unit(rows[1][2]),
            "placement": "malformed print: third number of printed row 2, position undeterminable",
        }
    )  # fmt: skip
    return out


def q_comparison_rows(
    geometry: Geometry | str, registry: Mapping[str, Any], readings: Sequence[str] | None = None
) -> list[dict[str, Any]]:
    """Entry-by-entry comparison of the Sec. 4.3 blocks with the derived numeric Hessians.

    Parameters
    ----------
    geometry : Geometry or str
        Joints (``paper_table`` is the paper's input; ``paper_formula`` for comparison).
    registry : mapping
        The claims registry (paper values of K6-K8).
    readings : sequence of str, optional
        Keys of :data:`READINGS`; default all.

    Returns
    -------
    list of dict
        Columns ``geometry, reading, claim, block, row, col, paper_value, derived_value,
        abs_error, tolerance, match, placement``. ``Q`` does not depend on the leg lengths. An
        entry without a position has ``derived_value``/``abs_error`` empty and ``match`` False.

    References
    ----------
    Zheng et al. (2023), Eqs. 28-30 and Sec. 4.3.
    """
    g = load_geometry(geometry)
    H = leg_hessians(g.a, g.b)
    readings = list(READINGS) if readings is None else list(readings)
    entries = printed_numeric_entries(registry)
    out = []
    for reading in readings:
        blocks = [derived_blocks(H[j], reading) for j in range(6)]
        for e in entries:
            row = {"geometry": g.name, "reading": reading, **e}
            if e["row"] is None:
                row.update(derived_value=None, abs_error=None, match=False)
            else:
                d = float(blocks[e["joint"] - 1][e["part"]][e["row"] - 1, e["col"] - 1]) + 0.0
                err = abs(d - e["paper_value"])
                row.update(derived_value=d, abs_error=err, match=bool(err <= e["tolerance"]))
            out.append(row)
    return out


def block_match_summary(geometry: Geometry | str, registry: Mapping[str, Any]) -> list[dict[str, Any]]:
    """For each printed Sec. 4.3 block, reading and joint index, how many placed entries agree.

    Tests whether a joint-index permutation or another reading (:data:`READINGS`) explains the
    printed numbers: a row with ``matched == placed`` means the derived block of that joint
    reproduces every placed printed entry within half a printed unit.

    Parameters
    ----------
    geometry : Geometry or str
        Joints, mm.
    registry : mapping
        Claims registry (K6-K8 paper values).

    Returns
    -------
    list of dict
        ``geometry, block, reading, joint, placed, matched, max_abs_error``.

    References
    ----------
    Zheng et al. (2023), Sec. 4.3.
    """
    g = load_geometry(geometry)
    H = leg_hessians(g.a, g.b)
    entries = [e for e in printed_numeric_entries(registry) if e["row"] is not None]
    out = []
    for blk in dict.fromkeys(e["block"] for e in entries):
        sel = [e for e in entries if e["block"] == blk]
        for reading in READINGS:
            for j in range(6):
                d = derived_blocks(H[j], reading)[sel[0]["part"]]
                errs = [abs(float(d[e["row"] - 1, e["col"] - 1]) - e["paper_value"]) for e in sel]
                ok = [err <= e["tolerance"] for err, e in zip(errs, sel, strict=True)]
                out.append(
                    {
                        "geometry": g.name,
                        "block": blk,
                        "reading": reading,
                        "joint": j + 1,
                        "placed": len(sel),
                        "matched": int(sum(ok)),
                        "max_abs_error": max(errs),
                    }
                )
    return out


def constant_vector(geometry: Geometry | str, P: ArrayLike, euler_deg: ArrayLike) -> dict[str, Any]:
    """``C`` of Eq. 27 at a pose, with the leg lengths from inverse kinematics (Eq. 46).

    Parameters
    ----------
    geometry : Geometry or str
        Joints, mm.
    P : array_like, shape (3,)
        Platform position, mm.
    euler_deg : array_like, shape (3,)
        ``(alpha, beta, gamma)`` of Eq. 17, degrees.

    Returns
    -------
    dict
        ``lengths`` (6,), ``C`` (8,), ``x`` (8,) the dual quaternion of the pose
        (``q_d = P q_r / 2``, vector parts first) and ``f_at_x`` (8,) the residual there.

    Notes
    -----
    .. math:: C_i = \\|a_i\\|^2 + \\|b_i\\|^2 - \\|l_i\\|^2

    References
    ----------
    Zheng et al. (2023), Eqs. 17, 27, 46.
    """
    from .kinematics import leg_lengths
    from .quaternion import dual_quaternion_from_pose, rotation_from_euler

    g = load_geometry(geometry)
    R = rotation_from_euler(np.asarray(euler_deg, dtype=float), degrees=True)
    P = np.asarray(P, dtype=float)
    lengths = leg_lengths(g, P, R)
    Q, C = quadratic_system(g, lengths)
    x = dual_quaternion_from_pose(P, R)
    return {"lengths": lengths, "C": C, "x": x, "f_at_x": residual(Q, C, x)}


def _block_verdict(rows: list[dict[str, Any]], claim: str) -> tuple[str, float, float, str]:
    sel = [r for r in rows if r["claim"] == claim]
    placed = [r for r in sel if r["row"] is not None]
    err = max(r["abs_error"] for r in placed)
    tol = max(r["tolerance"] for r in placed)
    bad = [f"{r['block']}({r['row']},{r['col']})" for r in placed if not r["match"]]
    return ("reproduced" if not bad and len(placed) == len(sel) else "not_reproduced"), err, tol, ", ".join(bad)


def model_verdicts(
    registry: Mapping[str, Any],
    P: ArrayLike,
    euler_deg: ArrayLike,
    geometry: Geometry | str = "paper_table",
    artefact: str = "results/model/q_comparison.csv",
    claim_ids: Sequence[str] = ("M1", "K5", "K6", "K7", "K8"),
) -> list[Verdict]:
    """Verdicts for claims M1, K5, K6, K7, K8 (or the subset ``claim_ids``).

    Parameters
    ----------
    registry : mapping
        Claims registry (paper values).
    P, euler_deg : array_like, shape (3,)
        The Sec. 4.3 test pose (mm; Eq. 17 angles in degrees).
    geometry : Geometry or str
        The paper's joints (default ``paper_table``).
    artefact : str
        Path of the comparison table named in the evidence.
    claim_ids : sequence of str
        Which verdicts to return (a claim may be decided by another stage, e.g. K5 by ``ik``).

    Returns
    -------
    list of Verdict

    References
    ----------
    Zheng et al. (2023), Eqs. 27-31, Sec. 4.3.
    """
    g = load_geometry(geometry)
    claims = {c["id"]: c for c in registry["claims"]}
    verdicts: list[Verdict] = []

    # M1: the structure of Eqs. 28-30 for the stated x.
    s = structure_comparison()["summary"]
    stated_ok = not s["mismatches_stated_x"]
    swapped_bad = s["mismatches_swapped_x"]
    m1 = {
        "q_d_q_d_block_8I": bool(s["qd_qd_block_is_8I"]),
        "q_r_q_r_block_8I": bool(s["qr_qr_block_is_8I"]),
        "derived_Q12_antisymmetric": bool(s["derived_Q12_antisymmetric"]),
        "derived_Q22_symmetric": bool(s["derived_Q22_symmetric"]),
        "printed_Q22_symmetric": bool(s["printed_Q22_symmetric"]),
        "entries_mismatching_for_stated_x": len(s["mismatches_stated_x"]),
        "entries_mismatching_for_x_qd_qr": [f"Q_i{b}({r},{c})" for b, r, c in swapped_bad],
        "derived_Q22_23": s["derived_Q22_23"],
        "printed_Q22_23": s["printed_Q22_23"],
    }
    verdicts.append(
        Verdict(
            "M1",
            m1,
            "reproduced" if stated_ok else "not_reproduced",
            "Exact sympy Hessian of |2q_d + q_r a - b q_r|^2 - l^2 (|q_r a|^2 -> |a|^2, |b q_r|^2 -> |b|^2) "
            "for symbolic a_i, b_i: for the stated x = (q_r, q_d) the 8E block is the q_d-q_d (second) "
            f"block, so {len(s['mismatches_stated_x'])} entries of Eqs. 28-30 fail; with x = (q_d, q_r) "
            "Eq. 29 holds exactly and Eq. 30 fails only at entries (2,3),(3,2) (derived "
            f"{s['derived_Q22_23']}, printed {s['printed_Q22_23']}; 'a b_ixiy' read as a_ix b_iy); "
            f"see {artefact.replace('q_comparison.csv', 'structure.txt')}.",
        )
    )

    # K5: C at the test pose with IK lengths.
    res = constant_vector(g, P, euler_deg)
    paper_c = claims["K5"]["paper_value"]["C"]
    tols = np.array([_half_unit(v) for v in paper_c])
    errs = np.abs(res["C"] - np.asarray(paper_c, dtype=float))
    ok = bool(np.all(errs <= tols))
    verdicts.append(
        Verdict(
            "K5",
            {"C": res["C"], "lengths": res["lengths"], "per_entry_abs_error": errs},
            "reproduced" if ok else "not_reproduced",
            f"C_i = |a_i|^2 + |b_i|^2 - l_i^2 with IK lengths (Eq. 46) at P=(5,15,100), Euler (8,-5,10) deg "
            f"(Eq. 17), {g.name} joints; largest error/tolerance ratio {float(np.max(errs / tols)):.3g}; "
            f"see {artefact.replace('q_comparison.csv', 'Q.npz')}.",
            abs_error=float(errs.max()),
            tolerance=float(tols.max()),
        )
    )

    # K6-K8: printed numeric blocks, under the paper's own reading = stated x order.
    H = leg_hessians(g.a, g.b)
    rows_stated = q_comparison_rows(g, registry, ["stated_x"])
    rows_swapped = q_comparison_rows(g, registry, ["swapped_x"])
    for cid in ("K6", "K7", "K8"):
        v_st, e_st, tol, bad_st = _block_verdict(rows_stated, cid)
        v_sw, e_sw, _, bad_sw = _block_verdict(rows_swapped, cid)
        blocks = sorted({r["block"] for r in rows_swapped if r["claim"] == cid})
        value = {
            reading: {blk: (derived_blocks(H[int(blk[2]) - 1], reading)[blk[3:]] + 0.0).tolist() for blk in blocks}
            for reading in ("stated_x", "swapped_x")
        }
        extra = ""
        if bad_sw:
            extra = (
                " The +-54.8 entries are 4(a_y b_x - a_x b_y) = +-54.72 exactly; +-54.8 is 4 x (+-13.7), the "
                "bracket +-13.68 rounded to 0.1 before multiplying."
            )
        if cid == "K7":
            extra += (
                " Q_522 is malformed as printed (13 numbers for 16 places; row 2's third number -3020 "
                "cannot be placed; entries (1,4),(2,3),(2,4),(3,4) are missing)."
            )
        n_placed = sum(1 for r in rows_stated if r["claim"] == cid and r["row"] is not None)
        n_bad_st = len(bad_st.split(", ")) if bad_st else 0
        if v_st == "reproduced":
            verdict, err = "reproduced", e_st
            msg = f"all {n_placed} placed entries agree for the stated x = (q_r, q_d)."
        else:
            verdict, err = "not_reproduced", e_st
            alt = "all agree" if not bad_sw else f"all but {bad_sw} agree (max error {e_sw:.3g})"
            msg = (
                f"for the stated x = (q_r, q_d) {n_bad_st} of {n_placed} placed entries disagree; with x read "
                f"as (q_d, q_r), Eq. 28's block order, {alt}."
            )
        verdicts.append(
            Verdict(
                cid,
                value,
                verdict,
                f"Numeric Hessian blocks for {g.name} joints compared entry by entry with Sec. 4.3 "
                f"(tolerance half a printed unit): {msg}{extra} See {artefact}.",
                abs_error=float(err),
                tolerance=float(tol),
            )
        )
    unknown = set(claim_ids) - {v.id for v in verdicts}
    if unknown:
        raise ValueError(f"claim_ids must be among M1, K5, K6, K7, K8; got {sorted(unknown)}")
    return [v for v in verdicts if v.id in claim_ids]
