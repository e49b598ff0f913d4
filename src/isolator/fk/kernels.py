r"""The arithmetic of the compiled FK driver (:mod:`isolator.fk.compiled`) on one flat work buffer (numba).

Internal to the driver: the layout of the work buffer, the packing of a problem into it, ``f`` and
``J`` of both models, their Newton steps and the linear solves. The driver and its entry points are in
:mod:`isolator.fk.compiled`; conventions in ``docs/equations.md``.

How the arithmetic is organised (issue 15; the same mathematics as the NumPy reference, cheaper):

* **One flat work buffer** of :data:`WORK_SIZE` floats holds everything (no array views, no
  allocation, helpers inlined), and the joints are stored **per component, padded to 8 legs**
  (:data:`_LANES`), so the leg loops are straight-line SIMD code.
* **Dual quaternions** (Eqs. 25-32): ``f`` and ``J`` from the six leg vectors
  ``w_i = 2 q_d + q_r a_i - b_i q_r`` (:func:`_dq_legs`): ``f_i = |w_i|^2 - s_i |q_r|^2 + C_i`` with
  ``s_i = |a_i|^2 + |b_i|^2``, ``df_i/dq_d = 4 w_i``, ``df_i/dq_r = 2 (b_i w_i - w_i a_i) - 2 s_i q_r``,
  and the two constraints ``|q_r|^2 - 1``, ``q_r . q_d`` -- the quadrics of Eq. 32 written through
  the closure of Eq. 25 instead of the dense 8 x 8 x 8 contraction of Eq. 35.
* **The Newton step** (Eq. 33) in rotated unknowns ``dq_r = q_r rho``, ``dq_d = q_r sigma``
  (:func:`_dq_newton_step`): the two constraint rows become closed form (``rho_0``, ``sigma_0``), the
  six leg rows a 6 x 6 system solved by a 3 x 3 Schur complement with adjugates (:func:`_solve6`),
  with partial-pivoting Gauss as the fallback when the pivot block is ill-conditioned
  (:data:`SCHUR_MIN_RATIO`).
* **The rotation-matrix model** (Eqs. 17, 46): ``J = [2 v_i | 2 (R a_i x v_i)^T T(beta, gamma)]``
  with ``v_i = P + R a_i - b_i`` and ``T`` the map from Euler rates to the angular velocity; the step
  solves ``[M | V] u = f / 2`` by the same :func:`_solve6` and maps back with ``T^{-1}`` in closed form.
* **Explicit fused multiply-adds** (:func:`_fma`, ``llvm.fma.f64``) in the hot loops, never
  ``fastmath``: LLVM's ``contract`` flag fuses differently in each caller the driver is inlined into
  (the batch, the timing study and the traced run then differ in the last bits), and ``nnan``/``ninf``
  would remove the NaN guards.

References
----------
Zheng et al. (2023), Eqs. 17, 25-36, 40, 46.
"""

from __future__ import annotations

import llvmlite.ir as llir
import numpy as np
from numba import njit, types
from numba.extending import intrinsic

from .euler import GIMBAL_LOCK_COS

__all__ = ["WORK_SIZE", "SCHUR_MIN_RATIO", "dq_residual_jacobian", "euler_residual_jacobian"]

#: Compiler options of every kernel: NumPy's error model (1/0 = inf, no exception), no fast-math flag
#: (FMAs are explicit, :func:`_fma`; ``nnan``/``ninf`` would remove the NaN guards).
_JIT = {"cache": True, "error_model": "numpy"}
_INLINE = dict(_JIT, inline="always")

#: The Schur route of :func:`_solve6` is taken when its 3 x 3 pivot block ``B1`` has a Hadamard ratio
#: ``|det| / prod(row norms)`` at least this (1 for orthogonal rows; the row-normalised block's
#: condition number is at most ~3 / ratio) and the Schur complement is not exactly singular; otherwise
#: the 6 x 6 system is solved by Gauss with partial pivoting. Block elimination without pivoting loses
#: about cond(B1) more digits than Gauss (``tests/fk/test_compiled.py`` bounds it); the FK systems
#: have ratios 0.2-0.4 (three legs' directions). An ill-conditioned Schur complement is the system's
#: own ill-conditioning (condition numbers of 1e5 are usual in mm): pivoting would not help there.
SCHUR_MIN_RATIO = 0.05


@intrinsic
def _fma(typingctx, a, b, c):  # type: ignore[no-untyped-def]
    """``a * b + c`` rounded once (``llvm.fma.f64``): an explicit fused multiply-add, the same in every
    compiled context (LLVM's ``contract`` flag would fuse differently after inlining into each caller,
    so the batch, the timing study and the traced run would differ in the last bits)."""
    sig = types.float64(types.float64, types.float64, types.float64)

    def codegen(context, builder, signature, args):  # type: ignore[no-untyped-def]
        d = llir.DoubleType()
        fn = builder.module.globals.get("llvm.fma.f64")
        if fn is None:
            fn = llir.Function(builder.module, llir.FunctionType(d, [d, d, d]), name="llvm.fma.f64")
        return builder.call(fn, args)

    return sig, codegen


@njit(**_INLINE)
def _dot3(a0, b0, a1, b1, a2, b2, c):  # type: ignore[no-untyped-def]
    """``a0 b0 + a1 b1 + a2 b2 + c`` by three fused multiply-adds."""
    return _fma(a0, b0, _fma(a1, b1, _fma(a2, b2, c)))


#: Legs per SIMD leg loop: the six legs padded to 8 (one AVX-512 vector, two AVX2 ones). The padding
#: lanes hold zero joints; their results are computed and never read.
_LANES = 8

# ---- the work buffer: offsets (float64 slots); "x 8" = per component, padded to 8 legs ---------
_DL = 0  # a_i - b_i, 3 x 8
_SM = 24  # a_i + b_i, 3 x 8
_S = 48  # s_i = |a_i|^2 + |b_i|^2, 8
_A = 56  # a_i, 3 x 8 (Euler)
_B = 80  # b_i, 3 x 8 (Euler)
_CC = 104  # C of Eq. 32 (8: C_7 = -1, C_8 = 0)
_LW = 112  # leg vectors w_i (4 x 8) / v_i (3 x 8)
_LG = 144  # gradients df_i/dq_r (4 x 8) / m_i = R a_i x v_i (3 x 8)
_LF = 176  # leg residuals, 8
_J = 184  # 8 x 8 Jacobian, row-major (Broyden start/restart)
_H = 248  # 8 x 8 inverse, row-major (A_k^{-1} of Eq. 40 or H_k)
_Z = 312  # the 6 x 6 reduced system, column-major with column stride 8: Z[i, j] at _Z + 8 j + i
_ZR = 360  # its right-hand side, 8
_ZU = 368  # its solution, 8
_ZS = 376  # 3 x 3 blocks, adjugates, B1^-1 A1 (27)
_X = 404  # x_k
_F = 412  # f(x_k)
_XN = 420  # x_{k+1}
_FN = 428  # f(x_{k+1})
_DX = 436  # step
_U = 444  # vectors of the rank-one updates
_W = 452
_XP = 460  # x_{k-1} (Eq. 40)
_GA = 468  # Gauss fallback: 6 x 6 row-major copy and right-hand side (42)
_TR = 512  # sin and cos of the Euler angles at x_k, 1 / cos(beta) (7)
_L2 = 520  # l_i^2 (Euler), 8

#: Length of the float64 work buffer of the driver (the last slot returns the fallback count).
WORK_SIZE = 536


# ---------------------------------------------------------------------------------------------
# guards: max|v_i| (NaN unless finite) over a slice of the work buffer
# ---------------------------------------------------------------------------------------------
@njit(**_INLINE)
def _max_abs(w, o, n):  # type: ignore[no-untyped-def]
    """``max|w[o:o+n]|`` as NumPy's ``max(abs(.))``: NaN if any entry is NaN, inf if any is infinite (so
    the guards' finiteness test is ``isfinite`` of the result, one branch-free pass)."""
    r = 0.0
    nan = False
    for i in range(n):
        v = w[o + i]
        a = abs(v)
        r = a if a > r else r
        nan = nan or (v != v)
    return np.nan if nan else r


@njit(**_INLINE)
def _copy(w, src, dst, n):  # type: ignore[no-untyped-def]
    for i in range(n):
        w[dst + i] = w[src + i]


# ---------------------------------------------------------------------------------------------
# the joints, per component and padded to 8 legs
# ---------------------------------------------------------------------------------------------
@njit(**_INLINE)
def _pack_joints(a, b, w):  # type: ignore[no-untyped-def]
    """The joints ``a``, ``b`` (6, 3) into ``w``: ``a - b``, ``a + b``, ``a``, ``b`` per component and
    ``s_i = |a_i|^2 + |b_i|^2``, padded with zeros to 8 legs. Once per geometry and work buffer."""
    for i in range(8):
        for c in range(3):
            ai = a[i, c] if i < 6 else 0.0
            bi = b[i, c] if i < 6 else 0.0
            w[_DL + 8 * c + i] = ai - bi
            w[_SM + 8 * c + i] = ai + bi
            w[_A + 8 * c + i] = ai
            w[_B + 8 * c + i] = bi
        if i < 6:
            w[_S + i] = (a[i, 0] * a[i, 0] + a[i, 1] * a[i, 1] + a[i, 2] * a[i, 2]) + (
                b[i, 0] * b[i, 0] + b[i, 1] * b[i, 1] + b[i, 2] * b[i, 2]
            )
        else:
            w[_S + i] = 0.0


@njit(**_INLINE)
def _pack_pose(C, lengths, x0, n, w):  # type: ignore[no-untyped-def]
    """One problem into ``w`` (joints already packed): ``C`` (8, Eq. 32), ``l_i^2``, ``x_0`` (``n``)."""
    for i in range(8):
        w[_CC + i] = C[i]
        w[_L2 + i] = lengths[i] * lengths[i] if i < 6 else 0.0
    for i in range(n):
        w[_X + i] = x0[i]


# ---------------------------------------------------------------------------------------------
# the dual-quaternion system (Eqs. 25-32) from the leg vectors
# ---------------------------------------------------------------------------------------------
@njit(**_INLINE)
def _dq_legs(w, ox, of, grad):  # type: ignore[no-untyped-def]
    """``f(x)`` (8) of Eq. 32 at ``w[of:]`` from ``x`` at ``w[ox:]`` through the leg vectors of the closure
    (Eq. 25) ``w_i`` (to ``_LW``) and, with ``grad``, ``df_i/dq_r`` to ``_LG``. Returns ``max|f|``
    (NaN-propagating)."""
    r1, r2, r3, r0 = w[ox], w[ox + 1], w[ox + 2], w[ox + 3]
    d1, d2, d3, d0 = w[ox + 4], w[ox + 5], w[ox + 6], w[ox + 7]
    n2 = (r1 * r1 + r2 * r2) + (r3 * r3 + r0 * r0)
    for i in range(_LANES):
        ex, ey, ez = w[_DL + i], w[_DL + 8 + i], w[_DL + 16 + i]
        sx, sy, sz = w[_SM + i], w[_SM + 8 + i], w[_SM + 16 + i]
        # w = 2 q_d + q_r [a, 0] - [b, 0] q_r: scalar 2 d0 - r.(a - b), vector 2 d + r0 (a - b) + r x (a + b)
        w1 = _dot3(r0, ex, r2, sz, -r3, sy, 2.0 * d1)
        w2 = _dot3(r0, ey, r3, sx, -r1, sz, 2.0 * d2)
        w3 = _dot3(r0, ez, r1, sy, -r2, sx, 2.0 * d3)
        w0 = _dot3(-r1, ex, -r2, ey, -r3, ez, 2.0 * d0)
        w[_LW + i], w[_LW + 8 + i], w[_LW + 16 + i], w[_LW + 24 + i] = w1, w2, w3, w0
        s = w[_S + i]
        w[_LF + i] = _fma(w1, w1, _fma(w2, w2, _fma(w3, w3, _fma(w0, w0, _fma(-s, n2, w[_CC + i])))))
        if grad:
            # df/dq_r = 2 ([b, 0] w - w [a, 0]) - 2 s q_r: scalar 2 w.(a - b), vector 2 ((a + b) x w - w0 (a - b))
            t = -s
            w[_LG + i] = 2.0 * _dot3(sy, w3, -sz, w2, -w0, ex, t * r1)
            w[_LG + 8 + i] = 2.0 * _dot3(sz, w1, -sx, w3, -w0, ey, t * r2)
            w[_LG + 16 + i] = 2.0 * _dot3(sx, w2, -sy, w1, -w0, ez, t * r3)
            w[_LG + 24 + i] = 2.0 * _dot3(w1, ex, w2, ey, w3, ez, t * r0)
    for i in range(6):
        w[of + i] = w[_LF + i]
    w[of + 6] = n2 - 1.0
    w[of + 7] = (r1 * d1 + r2 * d2) + (r3 * d3 + r0 * d0)
    return _max_abs(w, of, 8)


@njit(**_INLINE)
def _dq_jacobian(w, ox):  # type: ignore[no-untyped-def]
    """The 8 x 8 ``J`` of Eq. 35 at ``x`` (``w[ox:]``) to ``_J``, from the leg vectors and gradients of
    :func:`_dq_legs` (called with ``grad`` at the same ``x``)."""
    for i in range(6):
        for c in range(4):
            w[_J + 8 * i + c] = w[_LG + 8 * c + i]
            w[_J + 8 * i + 4 + c] = 4.0 * w[_LW + 8 * c + i]
    for c in range(4):
        w[_J + 48 + c] = 2.0 * w[ox + c]
        w[_J + 52 + c] = 0.0
        w[_J + 56 + c] = w[ox + 4 + c]
        w[_J + 60 + c] = w[ox + c]


# ---------------------------------------------------------------------------------------------
# linear algebra: the 6 x 6 solve (Schur complement, Gauss fallback), Gauss-Jordan inverse
# ---------------------------------------------------------------------------------------------
@njit(**_INLINE)
def _adj3(w, om, oa):  # type: ignore[no-untyped-def]
    """Adjugate of the 3 x 3 ``w[om:om+9]`` (row-major) to ``w[oa:]``; returns the determinant."""
    m00, m01, m02 = w[om], w[om + 1], w[om + 2]
    m10, m11, m12 = w[om + 3], w[om + 4], w[om + 5]
    m20, m21, m22 = w[om + 6], w[om + 7], w[om + 8]
    c00 = m11 * m22 - m12 * m21
    c01 = m12 * m20 - m10 * m22
    c02 = m10 * m21 - m11 * m20
    w[oa], w[oa + 3], w[oa + 6] = c00, c01, c02
    w[oa + 1] = m02 * m21 - m01 * m22
    w[oa + 4] = m00 * m22 - m02 * m20
    w[oa + 7] = m01 * m20 - m00 * m21
    w[oa + 2] = m01 * m12 - m02 * m11
    w[oa + 5] = m02 * m10 - m00 * m12
    w[oa + 8] = m00 * m11 - m01 * m10
    return m00 * c00 + m01 * c01 + m02 * c02


@njit(**_INLINE)
def _well_conditioned3(w, om, det):  # type: ignore[no-untyped-def]
    """Hadamard test of the 3 x 3 ``w[om:om+9]`` with determinant ``det``: ``|det| > SCHUR_MIN_RATIO *
    prod(row norms)``, squared (no square roots); False for NaN and for a zero row or determinant."""
    n0 = w[om] * w[om] + w[om + 1] * w[om + 1] + w[om + 2] * w[om + 2]
    n1 = w[om + 3] * w[om + 3] + w[om + 4] * w[om + 4] + w[om + 5] * w[om + 5]
    n2 = w[om + 6] * w[om + 6] + w[om + 7] * w[om + 7] + w[om + 8] * w[om + 8]
    return det * det > (SCHUR_MIN_RATIO * SCHUR_MIN_RATIO) * (n0 * n1 * n2)


@njit(**_INLINE)
def _pivot_row(w, o, stride, k, n):  # type: ignore[no-untyped-def]
    """Partial pivoting in column ``k`` of the row-major matrix at ``w[o:]`` (row ``stride``): the row
    ``p >= k`` of the largest ``|A[p, k]|`` (the first of equals, as LAPACK's getrf); -1 if it is 0 or NaN."""
    p = k
    m = abs(w[o + stride * k + k])
    for i in range(k + 1, n):
        a = abs(w[o + stride * i + k])
        if a > m:
            m = a
            p = i
    return p if m > 0.0 else -1


@njit(**_INLINE)
def _gauss6(w):  # type: ignore[no-untyped-def]
    """Partial-pivoting Gauss on the 6 x 6 ``Z`` (``_Z``) with right-hand side ``_ZR`` (both copied,
    row-major, to ``_GA``); the solution to ``_ZU``. False for an exactly zero (or NaN) pivot (LAPACK
    getrf's ``info > 0``)."""
    n = 6
    g = _GA
    for i in range(6):
        for j in range(6):
            w[g + 6 * i + j] = w[_Z + 8 * j + i]
        w[g + 36 + i] = w[_ZR + i]
    for k in range(n):
        p = _pivot_row(w, g, 6, k, n)
        if p < 0:
            return False
        if p != k:
            for j in range(k, n):
                t = w[g + 6 * k + j]
                w[g + 6 * k + j] = w[g + 6 * p + j]
                w[g + 6 * p + j] = t
            t = w[g + 36 + k]
            w[g + 36 + k] = w[g + 36 + p]
            w[g + 36 + p] = t
        inv = 1.0 / w[g + 6 * k + k]
        for i in range(k + 1, n):
            li = w[g + 6 * i + k] * inv
            for j in range(k + 1, n):
                w[g + 6 * i + j] -= li * w[g + 6 * k + j]
            w[g + 36 + i] -= li * w[g + 36 + k]
    for i in range(n - 1, -1, -1):
        s = w[g + 36 + i]
        for j in range(i + 1, n):
            s -= w[g + 6 * i + j] * w[_ZU + j]
        w[_ZU + i] = s / w[g + 6 * i + i]
    return True


@njit(**_INLINE)
def _solve6(w):  # type: ignore[no-untyped-def]
    r"""Solve the 6 x 6 ``Z u = r`` of a Newton step (Eq. 33; ``Z`` at ``_Z``, column-major, ``r`` at ``_ZR``,
    ``u`` to ``_ZU``).

    With ``Z = [[A1, B1], [A2, B2]]`` (3 x 3 blocks; block row 1 is rows 0, 2, 4 -- one leg of each
    pair of a hexapod, three well-spread directions -- block row 2 rows 1, 3, 5; the callers put the
    leg-direction columns in ``B``): ``E = B1^{-1} A1``, ``e = B1^{-1} r1``, the Schur complement ``S = A2 - B2 E``,
    ``u_1 = S^{-1} (r2 - B2 e)``, ``u_2 = e - E u_1``, inverses by adjugates, everything scaled by
    ``det B1`` until the end so that no division waits on the chain. Falls back to
    :func:`_gauss6` when ``B1`` has a Hadamard ratio below :data:`SCHUR_MIN_RATIO` or ``S`` is exactly
    singular. Returns ``(solved, used_fallback)``.
    """
    s = _ZS
    for i in range(3):
        for j in range(3):
            w[s + 3 * i + j] = w[_Z + 8 * (3 + j) + 2 * i]  # B1: rows 0, 2, 4
    det1 = _adj3(w, s, s + 9)
    if not _well_conditioned3(w, s, det1):
        return _gauss6(w), True
    # scaled by det1 (no division on the dependency chain): E' = adj(B1) A1 (to s + 18),
    # e' = adj(B1) r1 (to _ZU + 3), S' = det1 A2 - B2 E' = det1 S (to s), t' = det1 r2 - B2 e' (to _ZU)
    for i in range(3):
        a0, a1, a2 = w[s + 9 + 3 * i], w[s + 10 + 3 * i], w[s + 11 + 3 * i]
        for j in range(3):
            w[s + 18 + 3 * i + j] = _dot3(a0, w[_Z + 8 * j], a1, w[_Z + 8 * j + 2], a2, w[_Z + 8 * j + 4], 0.0)
        w[_ZU + 3 + i] = _dot3(a0, w[_ZR], a1, w[_ZR + 2], a2, w[_ZR + 4], 0.0)
    for i in range(3):
        b0, b1, b2 = w[_Z + 25 + 2 * i], w[_Z + 33 + 2 * i], w[_Z + 41 + 2 * i]  # B2: rows 1, 3, 5
        for j in range(3):
            w[s + 3 * i + j] = _dot3(
                -b0, w[s + 18 + j], -b1, w[s + 21 + j], -b2, w[s + 24 + j], det1 * w[_Z + 8 * j + 2 * i + 1]
            )
        w[_ZU + i] = _dot3(-b0, w[_ZU + 3], -b1, w[_ZU + 4], -b2, w[_ZU + 5], det1 * w[_ZR + 2 * i + 1])
    det2 = _adj3(w, s, s + 9)
    if not (det2 != 0.0 and np.isfinite(det2)):  # S exactly singular: let the pivoted Gauss decide
        return _gauss6(w), True
    inv2 = 1.0 / det2
    inv1 = 1.0 / det1
    t0, t1, t2 = w[_ZU], w[_ZU + 1], w[_ZU + 2]
    for i in range(3):  # u_1 = S'^-1 t'
        w[_ZU + i] = inv2 * _dot3(w[s + 9 + 3 * i], t0, w[s + 10 + 3 * i], t1, w[s + 11 + 3 * i], t2, 0.0)
    u0, u1, u2 = w[_ZU], w[_ZU + 1], w[_ZU + 2]
    for i in range(3):  # u_2 = (e' - E' u_1) / det1
        w[_ZU + 3 + i] = inv1 * _dot3(
            -w[s + 18 + 3 * i], u0, -w[s + 19 + 3 * i], u1, -w[s + 20 + 3 * i], u2, w[_ZU + 3 + i]
        )
    return True, False


@njit(**_JIT)
def _gauss_inverse_flat(w, oa, oi):  # type: ignore[no-untyped-def]
    """``w[oi:oi+64] <- A^{-1}`` for the 8 x 8 ``A = w[oa:oa+64]`` (row-major, destroyed), Gauss-Jordan
    with partial pivoting; False for an exactly zero (or NaN) pivot."""
    n = 8
    for i in range(n):
        for j in range(n):
            w[oi + 8 * i + j] = 1.0 if i == j else 0.0
    for k in range(n):
        p = _pivot_row(w, oa, 8, k, n)
        if p < 0:
            return False
        if p != k:
            for j in range(n):
                t = w[oa + 8 * k + j]
                w[oa + 8 * k + j] = w[oa + 8 * p + j]
                w[oa + 8 * p + j] = t
                t = w[oi + 8 * k + j]
                w[oi + 8 * k + j] = w[oi + 8 * p + j]
                w[oi + 8 * p + j] = t
        inv = 1.0 / w[oa + 8 * k + k]
        for j in range(n):
            w[oa + 8 * k + j] *= inv
            w[oi + 8 * k + j] *= inv
        for i in range(n):
            if i != k:
                li = w[oa + 8 * i + k]
                if li != 0.0:
                    for j in range(n):
                        w[oa + 8 * i + j] -= li * w[oa + 8 * k + j]
                        w[oi + 8 * i + j] -= li * w[oi + 8 * k + j]
    return True


# ---------------------------------------------------------------------------------------------
# the Newton steps of the two models
# ---------------------------------------------------------------------------------------------
@njit(**_INLINE)
def _dq_newton_step(w):  # type: ignore[no-untyped-def]
    r"""``dx = J(x)^{-1} f(x)`` (Eq. 33) to ``_DX``, from :func:`_dq_legs` (with ``grad``) at ``x``.

    In rotated unknowns ``dq_r = q_r rho``, ``dq_d = q_r sigma``: a row ``g . dq_r + h . dq_d`` becomes
    ``(q_r^* g) . rho + (q_r^* h) . sigma``, so the constraint rows give ``rho_0 = f_7 / (2|q_r|^2)`` and
    ``sigma_0 = (f_8 - (q_r^* q_d) . rho) / |q_r|^2``; the six leg rows are then 6 x 6 in
    ``(rho_v, sigma_v)`` (:func:`_solve6`). Returns ``(solved, used_fallback)``.
    """
    ox, of = _X, _F
    r1, r2, r3, r0 = w[ox], w[ox + 1], w[ox + 2], w[ox + 3]
    d1, d2, d3, d0 = w[ox + 4], w[ox + 5], w[ox + 6], w[ox + 7]
    n2 = (r1 * r1 + r2 * r2) + (r3 * r3 + r0 * r0)
    if not (n2 > 0.0):
        return False, False
    in2 = 1.0 / n2
    rho0 = 0.5 * w[of + 6] * in2
    # h = q_r^* q_d (q^* p: scalar q0 p0 + q.p, vector q0 p - p0 q - q x p)
    h0 = r0 * d0 + (r1 * d1 + r2 * d2 + r3 * d3)
    h1 = r0 * d1 - d0 * r1 - (r2 * d3 - r3 * d2)
    h2 = r0 * d2 - d0 * r2 - (r3 * d1 - r1 * d3)
    h3 = r0 * d3 - d0 * r3 - (r1 * d2 - r2 * d1)
    c8 = (w[of + 7] - h0 * rho0) * in2  # sigma_0 = c8 - (h_v . rho_v) / |q_r|^2
    for i in range(_LANES):  # padded lanes 6, 7 are computed and never read
        v1, v2, v3, v0 = w[_LW + i], w[_LW + 8 + i], w[_LW + 16 + i], w[_LW + 24 + i]
        g1, g2, g3, g0 = w[_LG + i], w[_LG + 8 + i], w[_LG + 16 + i], w[_LG + 24 + i]
        u0 = _fma(r0, v0, _dot3(r1, v1, r2, v2, r3, v3, 0.0))  # q_r^* w_i
        u1 = _fma(r0, v1, _dot3(-v0, r1, -r2, v3, r3, v2, 0.0))
        u2 = _fma(r0, v2, _dot3(-v0, r2, -r3, v1, r1, v3, 0.0))
        u3 = _fma(r0, v3, _dot3(-v0, r3, -r1, v2, r2, v1, 0.0))
        p0 = _fma(r0, g0, _dot3(r1, g1, r2, g2, r3, g3, 0.0))  # q_r^* (df_i/dq_r)
        p1 = _fma(r0, g1, _dot3(-g0, r1, -r2, g3, r3, g2, 0.0))
        p2 = _fma(r0, g2, _dot3(-g0, r2, -r3, g1, r1, g3, 0.0))
        p3 = _fma(r0, g3, _dot3(-g0, r3, -r1, g2, r2, g1, 0.0))
        k = 4.0 * u0 * in2
        w[_Z + i], w[_Z + 8 + i], w[_Z + 16 + i] = _fma(-k, h1, p1), _fma(-k, h2, p2), _fma(-k, h3, p3)
        w[_Z + 24 + i], w[_Z + 32 + i], w[_Z + 40 + i] = 4.0 * u1, 4.0 * u2, 4.0 * u3
        w[_ZR + i] = _fma(-p0, rho0, _fma(-4.0 * u0, c8, w[_LF + i]))
    solved, fallback = _solve6(w)
    if not solved:
        return False, fallback
    q1, q2, q3 = w[_ZU], w[_ZU + 1], w[_ZU + 2]  # rho_v
    s1, s2, s3 = w[_ZU + 3], w[_ZU + 4], w[_ZU + 5]  # sigma_v
    s0 = c8 - (h1 * q1 + h2 * q2 + h3 * q3) * in2
    # dq_r = q_r rho, dq_d = q_r sigma (p q: scalar p0 q0 - p.q, vector p0 q + q0 p + p x q)
    w[_DX] = _fma(r0, q1, _dot3(rho0, r1, r2, q3, -r3, q2, 0.0))
    w[_DX + 1] = _fma(r0, q2, _dot3(rho0, r2, r3, q1, -r1, q3, 0.0))
    w[_DX + 2] = _fma(r0, q3, _dot3(rho0, r3, r1, q2, -r2, q1, 0.0))
    w[_DX + 3] = _fma(r0, rho0, _dot3(-r1, q1, -r2, q2, -r3, q3, 0.0))
    w[_DX + 4] = _fma(r0, s1, _dot3(s0, r1, r2, s3, -r3, s2, 0.0))
    w[_DX + 5] = _fma(r0, s2, _dot3(s0, r2, r3, s1, -r1, s3, 0.0))
    w[_DX + 6] = _fma(r0, s3, _dot3(s0, r3, r1, s2, -r2, s1, 0.0))
    w[_DX + 7] = _fma(r0, s0, _dot3(-r1, s1, -r2, s2, -r3, s3, 0.0))
    return True, fallback


@njit(**_INLINE)
def rotation_eq17(sa, ca, sb, cb, sg, cg):  # type: ignore[no-untyped-def]
    """The nine entries (row-major) of ``R = R_z(gamma) R_y(beta) R_x(alpha)`` of Eq. 17 from the sines and
    cosines of ``(alpha, beta, gamma)``: the compiled twin of :func:`isolator.quaternion.rotation_from_euler`."""
    return (
        cb * cg, sa * sb * cg - ca * sg, ca * sb * cg + sa * sg,
        cb * sg, ca * cg + sa * sb * sg, -sa * cg + ca * sb * sg,
        -sb, sa * cb, ca * cb,
    )  # fmt: skip


@njit(**_INLINE)
def _euler_legs(w, oy, of):  # type: ignore[no-untyped-def]
    """Residuals ``|P + R a_i - b_i|^2 - l_i^2`` (Eq. 46, ``R`` by Eq. 17) at ``y = w[oy:oy+6]`` to
    ``w[of:]``; the Newton system ``[m_i | v_i] u = f_i / 2`` (``m_i = R a_i x v_i``, half the rows of
    ``J`` below, exactly) to ``_Z``/``_ZR``, the angles' sines and cosines and ``1 / cos(beta)`` to
    ``_TR``. Returns ``max|f|``."""
    px, py, pz = w[oy], w[oy + 1], w[oy + 2]
    sa, ca = np.sin(w[oy + 3]), np.cos(w[oy + 3])
    sb, cb = np.sin(w[oy + 4]), np.cos(w[oy + 4])
    sg, cg = np.sin(w[oy + 5]), np.cos(w[oy + 5])
    w[_TR], w[_TR + 1], w[_TR + 2], w[_TR + 3], w[_TR + 4], w[_TR + 5] = sa, ca, sb, cb, sg, cg
    w[_TR + 6] = 1.0 / cb  # off the dependency chain of the step
    R00, R01, R02, R10, R11, R12, R20, R21, R22 = rotation_eq17(sa, ca, sb, cb, sg, cg)
    for i in range(_LANES):
        a0, a1, a2 = w[_A + i], w[_A + 8 + i], w[_A + 16 + i]
        e0 = _dot3(R00, a0, R01, a1, R02, a2, 0.0)
        e1 = _dot3(R10, a0, R11, a1, R12, a2, 0.0)
        e2 = _dot3(R20, a0, R21, a1, R22, a2, 0.0)
        v0 = px + e0 - w[_B + i]
        v1 = py + e1 - w[_B + 8 + i]
        v2 = pz + e2 - w[_B + 16 + i]
        # the Newton rows [m_i | v_i] straight into the reduced system's columns (J / 2: exact)
        w[_Z + 24 + i], w[_Z + 32 + i], w[_Z + 40 + i] = v0, v1, v2
        w[_Z + i] = _fma(e1, v2, -e2 * v1)
        w[_Z + 8 + i] = _fma(e2, v0, -e0 * v2)
        w[_Z + 16 + i] = _fma(e0, v1, -e1 * v0)
        fi = _dot3(v0, v0, v1, v1, v2, v2, -w[_L2 + i])
        w[_LF + i] = fi
        w[_ZR + i] = 0.5 * fi
    for i in range(6):
        w[of + i] = w[_LF + i]
    return _max_abs(w, of, 6)


@njit(**_INLINE)
def _euler_newton_step(w):  # type: ignore[no-untyped-def]
    r"""``dy = J(y)^{-1} f(y)`` to ``_DX`` for the rotation-matrix model (Eq. 46), from :func:`_euler_legs` at ``y``.

    ``J = [2 V | 2 M T]`` (``dR/d theta_j a = omega_j x R a`` with ``omega = T theta'``, ``T`` of
    Eq. 17's ``R = R_z(gamma) R_y(beta) R_x(alpha)``): solve ``[M | V] (d phi, dP) = f / 2`` (set up by
    :func:`_euler_legs`) by :func:`_solve6`, then ``d theta = T^{-1} d phi`` in closed form. Returns
    ``(solved, used_fallback)``.
    """
    solved, fallback = _solve6(w)
    sb, cb, sg, cg = w[_TR + 2], w[_TR + 3], w[_TR + 4], w[_TR + 5]
    if not solved or abs(cb) <= GIMBAL_LOCK_COS:  # T is singular at beta = +-90 deg (gimbal lock)
        return False, fallback
    wx, wy, wz = w[_ZU], w[_ZU + 1], w[_ZU + 2]
    da = _fma(cg, wx, sg * wy) * w[_TR + 6]
    w[_DX], w[_DX + 1], w[_DX + 2] = w[_ZU + 3], w[_ZU + 4], w[_ZU + 5]
    w[_DX + 3] = da
    w[_DX + 4] = _fma(cg, wy, -sg * wx)
    w[_DX + 5] = _fma(sb, da, wz)
    return True, fallback


@njit(**_JIT)
def dq_residual_jacobian(a, b, C, x, f, J):  # type: ignore[no-untyped-def]
    """``f(x)`` (8) and ``J(x)`` (8 x 8) of Eqs. 32, 35 as the driver computes them (from the leg vectors);
    returns ``max|f|``. For tests and callers outside the driver."""
    w = np.zeros(WORK_SIZE)
    _pack_joints(a, b, w)
    _pack_pose(C, C, x, 8, w)
    r = _dq_legs(w, _X, _F, True)
    _dq_jacobian(w, _X)
    for i in range(8):
        f[i] = w[_F + i]
        for j in range(8):
            J[i, j] = w[_J + 8 * i + j]
    return r


@njit(**_JIT)
def euler_residual_jacobian(a, b, lengths, y, f, J):  # type: ignore[no-untyped-def]
    """Residuals (6) of Eq. 46 and their Jacobian (6 x 6, ``[2 V | 2 M T]``) as the driver computes them;
    returns ``max|f|``. For tests and callers outside the driver."""
    w = np.zeros(WORK_SIZE)
    _pack_joints(a, b, w)
    for i in range(6):
        w[_L2 + i] = lengths[i] * lengths[i]
        w[_X + i] = y[i]
    r = _euler_legs(w, _X, _F)
    sb, cb = np.sin(y[4]), np.cos(y[4])
    sg, cg = np.sin(y[5]), np.cos(y[5])
    for i in range(6):
        f[i] = w[_F + i]
        m0, m1, m2 = w[_Z + i], w[_Z + 8 + i], w[_Z + 16 + i]
        J[i, 0], J[i, 1], J[i, 2] = 2.0 * w[_Z + 24 + i], 2.0 * w[_Z + 32 + i], 2.0 * w[_Z + 40 + i]
        # T columns: d omega / d(alpha, beta, gamma) = (cb cg, cb sg, -sb), (-sg, cg, 0), (0, 0, 1)
        J[i, 3] = 2.0 * (m0 * cb * cg + m1 * cb * sg - m2 * sb)
        J[i, 4] = 2.0 * (-m0 * sg + m1 * cg)
        J[i, 5] = 2.0 * m2
    return r
