r"""The derived numeric model of Sec. 3.3-3.4: eight quadrics ``f(x) = x^T Q x / 2 + C`` (Eqs. 27-35).

The conventions (the order of ``x``, the sign of ``q_d``, units) are stated once in
``docs/equations.md``. Every quadric is ``f_i(x) = x^T Q_i x / 2 + C_i`` with ``Q_i`` the
**symmetric Hessian** of ``f_i`` (Eq. 27), so ``J(x)`` with rows ``x^T Q_i`` (Eq. 35) is the true
derivative; :mod:`isolator.model.exact` holds the exact (sympy) form.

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
first, which is the ordering ``(q_d, q_r)``. See :func:`isolator.model.printed.structure_comparison`.

References
----------
Zheng et al. (2023), Symmetry 15, 562, Sec. 3.3 (Eqs. 25-31) and Sec. 3.4 (Eqs. 32, 35).
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..geometry import Geometry, check_geometry

FloatArray = NDArray[np.float64]

__all__ = ["leg_hessians", "quadratic_system", "residual", "jacobian"]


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
    :func:`isolator.model.exact.leg_equation_exact` (checked exactly in the tests).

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


def quadratic_system(geometry: Geometry, lengths: ArrayLike) -> tuple[FloatArray, FloatArray]:
    r"""Numeric ``(Q, C)`` of Eq. 32 for a geometry and six leg lengths.

    Parameters
    ----------
    geometry : Geometry
        Joints ``a_i``, ``b_i`` (mm), parsed once by :func:`isolator.geometry.load_geometry`.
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
    TypeError
        ``geometry`` is not a :class:`~isolator.geometry.Geometry`.
    ValueError
        ``lengths`` of the wrong shape, not finite or not positive.

    Notes
    -----
    .. math:: f(x) = \tfrac12 x^T Q x + C

    References
    ----------
    Zheng et al. (2023), Eqs. 27, 31, 32.
    """
    check_geometry(geometry)
    g = geometry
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
