r"""Timing of the forward-kinematics solvers on one compiled footing (Sec. 4.4, claim F4).

The kernels of :mod:`isolator.kernels` record every iterate (for Figs. 9-11) and call LAPACK through
numba's wrappers; both cost more than the arithmetic of an 8 x 8 problem. The **lean solvers** here
run the *same update rules with the same termination tests* (residual test ``max|f| <= f_tol``
before every update, iteration limit, divergence guard ``max|x| > x_max``, NaN/inf guard, singular
pivot) but keep no history, allocate nothing (a caller-owned work buffer) and solve / invert with one
hand-written Gaussian elimination with partial pivoting shared by every solver. Their iterates agree
with the reference kernels to rounding (``tests/test_timing.py``).

Shared arithmetic (what "the same footing" means)
-------------------------------------------------
* ``J(x)`` (Eq. 35): dense ``J[i, k] = sum_j x_j Q[i, j, k]`` (8 x 8 x 8 multiply-adds).
* ``f(x)`` (Eq. 32): by Eq. 36, ``f = J(x) x / 2 + C``, so an ``f`` evaluation costs one ``J``
  evaluation plus 8 dot products, for **every** dual-quaternion solver. For this quadratic system
  the function value is not cheaper than the Jacobian, which is what decides F4.
* ``newton_euler``: ``f`` and ``J`` of the rotation-matrix model (Eq. 17, 46) in one pass, 6 x 6.
* Linear solve / inverse: Gaussian elimination with partial pivoting (exact-zero pivot = singular,
  as LAPACK getrf).

What is timed
-------------
One call of a lean solver on precomputed inputs: ``(Q, C)`` for the dual-quaternion solvers (``Q``
depends on the joints only, ``C_i = |a_i|^2 + |b_i|^2 - l_i^2``), ``(a, b, l)`` for
``newton_euler``, and the initial guess in the solver's own unknowns. Building ``C`` (6
subtractions), converting the guess, decoding the pose and the IK verification are outside the timed
region for every solver alike. The timer is the CPU time-stamp counter (``llvm.readcyclecounter``,
fenced by ``lfence`` on x86) read inside the compiled loop, so no Python call overhead and no JIT
compilation enters; ticks are converted to nanoseconds with a frequency calibrated against
``time.perf_counter_ns`` (:func:`tick_frequency_hz`).

Conventions
-----------
``x = (q_r1, q_r2, q_r3, q_r0, q_d1, q_d2, q_d3, q_d0)`` (vector parts first, ``q_d = P q_r / 2``);
``y = (P_x, P_y, P_z, alpha, beta, gamma)`` (mm, radians, Eq. 17).

References
----------
Zheng et al. (2023), Eqs. 17, 32-36, 40, 46; Sec. 4.3-4.5.
"""

from __future__ import annotations

import math
import platform
import time
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from llvmlite import ir
from numba import njit, prange, types
from numba.core import cgutils
from numba.extending import intrinsic
from numpy.typing import NDArray

from . import kernels as _k

FloatArray = NDArray[np.float64]

__all__ = [
    "LEAN_METHODS",
    "METHOD_CODES",
    "WORK_SIZE",
    "FLOPS_PER_ITERATION",
    "flops_per_iteration",
    "read_ticks",
    "tick_frequency_hz",
    "newton_dq_solve",
    "broyden_paper_solve",
    "broyden_solve",
    "newton_euler_solve",
    "solve_one",
    "time_solves",
    "solve_batch",
    "timer_overhead_ticks",
    "spin_kernel",
    "time_spin",
]

#: Solvers with a lean kernel, and their integer codes inside the compiled dispatch.
LEAN_METHODS = ("newton_dq", "broyden", "broyden_paper", "newton_euler")
METHOD_CODES = {m: i for i, m in enumerate(LEAN_METHODS)}
_M_NEWTON_DQ, _M_BROYDEN, _M_BROYDEN_PAPER, _M_NEWTON_EULER = range(4)

#: Length of the float64 work buffer every lean solver needs.
WORK_SIZE = 6 * 64 + 8 * 8

_X86 = platform.machine().lower() in ("x86_64", "amd64", "i386", "i686")


# ---------------------------------------------------------------------------------------------
# the timer
# ---------------------------------------------------------------------------------------------
@intrinsic
def _readcyclecounter(typingctx):  # type: ignore[no-untyped-def]
    sig = types.int64()

    def codegen(context, builder, signature, args):  # type: ignore[no-untyped-def]
        if _X86:  # keep the counter read from drifting across the timed instructions
            fence = cgutils.get_or_insert_function(
                builder.module, ir.FunctionType(ir.VoidType(), []), "llvm.x86.sse2.lfence"
            )
            builder.call(fence, [])
        fn = cgutils.get_or_insert_function(
            builder.module, ir.FunctionType(ir.IntType(64), []), "llvm.readcyclecounter"
        )
        out = builder.call(fn, [])
        if _X86:
            builder.call(fence, [])
        return out

    return sig, codegen


@njit(cache=True, error_model="numpy")
def read_ticks() -> int:
    """The CPU time-stamp counter (ticks; see :func:`tick_frequency_hz`)."""
    return _readcyclecounter()


def tick_frequency_hz(duration_s: float = 0.05, rounds: int = 3) -> float:
    """Ticks per second of :func:`read_ticks`, calibrated against ``time.perf_counter_ns``.

    Parameters
    ----------
    duration_s : float
        Length of each calibration interval (busy wait), seconds.
    rounds : int
        Number of intervals; the median is returned.

    Returns
    -------
    float

    Raises
    ------
    RuntimeError
        If the counter does not advance (a platform without a readable cycle counter).
    """
    read_ticks()  # compile / load before measuring
    est = []
    for _ in range(rounds):
        t0, c0 = time.perf_counter_ns(), read_ticks()
        while time.perf_counter_ns() - t0 < duration_s * 1e9:
            pass
        c1, t1 = read_ticks(), time.perf_counter_ns()
        est.append((c1 - c0) / ((t1 - t0) * 1e-9))
    f = float(np.median(est))
    if not (f > 1e6 and math.isfinite(f)):
        raise RuntimeError(f"the cycle counter does not advance (estimated {f:g} Hz); cannot time solvers")
    return f


@njit(cache=True, error_model="numpy")
def timer_overhead_ticks(n: int) -> float:
    """Median ticks of an empty timed region (two counter reads), over ``n`` trials."""
    t = np.empty(n)
    for i in range(n):
        t0 = read_ticks()
        t1 = read_ticks()
        t[i] = t1 - t0
    return np.median(t)


# ---------------------------------------------------------------------------------------------
# shared arithmetic
# ---------------------------------------------------------------------------------------------
@njit(cache=True, error_model="numpy")
def _jac_f(Q, C, x, J, f):
    """``J = x^T Q`` (Eq. 35) and ``f = J x / 2 + C`` (Eq. 36) in place; returns ``max|f|`` (NaN-propagating).

    The size is the literal 8 of the dual-quaternion system, so the compiler unrolls and vectorises.
    """
    n = 8
    for i in range(n):
        for k in range(n):
            J[i, k] = 0.0
        for j in range(n):
            xj = x[j]
            for k in range(n):
                J[i, k] += xj * Q[i, j, k]
    r = 0.0
    for i in range(n):
        acc = 0.0
        for k in range(n):
            acc += J[i, k] * x[k]
        f[i] = 0.5 * acc + C[i]
        a = abs(f[i])
        if not (a <= r):
            r = a
    return r


@njit(cache=True, error_model="numpy")
def _max_abs(v):
    r = 0.0
    for i in range(v.shape[0]):
        a = abs(v[i])
        if not (a <= r):
            r = a
    return r


@njit(cache=True, error_model="numpy")
def _finite(v):
    for i in range(v.shape[0]):
        if not np.isfinite(v[i]):
            return False
    return True


@njit(cache=True, error_model="numpy")
def _gauss_solve8(A, b):
    """``b <- A^{-1} b`` by Gaussian elimination with partial pivoting; ``A`` is destroyed.

    8 x 8 (a literal size). Returns False for an exactly zero (or NaN) pivot, like LAPACK getrf's
    ``info > 0``.
    """
    n = 8
    for k in range(n):
        p = k
        m = abs(A[k, k])
        for i in range(k + 1, n):
            a = abs(A[i, k])
            if a > m:
                m = a
                p = i
        if not (m > 0.0):
            return False
        if p != k:
            for j in range(k, n):
                t = A[k, j]
                A[k, j] = A[p, j]
                A[p, j] = t
            t = b[k]
            b[k] = b[p]
            b[p] = t
        inv = 1.0 / A[k, k]
        for i in range(k + 1, n):
            li = A[i, k] * inv
            for j in range(k + 1, n):
                A[i, j] -= li * A[k, j]
            b[i] -= li * b[k]
    for i in range(n - 1, -1, -1):
        s = b[i]
        for j in range(i + 1, n):
            s -= A[i, j] * b[j]
        b[i] = s / A[i, i]
    return True


@njit(cache=True, error_model="numpy")
def _gauss_solve6(A, b):
    """``b <- A^{-1} b`` by Gaussian elimination with partial pivoting; ``A`` is destroyed.

    The 6 x 6 copy of :func:`_gauss_solve8` (sizes are literals so the compiler unrolls).
    """
    n = 6
    for k in range(n):
        p = k
        m = abs(A[k, k])
        for i in range(k + 1, n):
            a = abs(A[i, k])
            if a > m:
                m = a
                p = i
        if not (m > 0.0):
            return False
        if p != k:
            for j in range(k, n):
                t = A[k, j]
                A[k, j] = A[p, j]
                A[p, j] = t
            t = b[k]
            b[k] = b[p]
            b[p] = t
        inv = 1.0 / A[k, k]
        for i in range(k + 1, n):
            li = A[i, k] * inv
            for j in range(k + 1, n):
                A[i, j] -= li * A[k, j]
            b[i] -= li * b[k]
    for i in range(n - 1, -1, -1):
        s = b[i]
        for j in range(i + 1, n):
            s -= A[i, j] * b[j]
        b[i] = s / A[i, i]
    return True


@njit(cache=True, error_model="numpy")
def _gauss_inverse(A, Ainv):
    """``Ainv <- A^{-1}`` (8 x 8) by Gauss-Jordan elimination with partial pivoting; ``A`` is destroyed."""
    n = 8
    for i in range(n):
        for j in range(n):
            Ainv[i, j] = 1.0 if i == j else 0.0
    for k in range(n):
        p = k
        m = abs(A[k, k])
        for i in range(k + 1, n):
            a = abs(A[i, k])
            if a > m:
                m = a
                p = i
        if not (m > 0.0):
            return False
        if p != k:
            for j in range(n):
                t = A[k, j]
                A[k, j] = A[p, j]
                A[p, j] = t
                t = Ainv[k, j]
                Ainv[k, j] = Ainv[p, j]
                Ainv[p, j] = t
        inv = 1.0 / A[k, k]
        for j in range(n):
            A[k, j] *= inv
            Ainv[k, j] *= inv
        for i in range(n):
            if i != k:
                li = A[i, k]
                if li != 0.0:
                    for j in range(n):
                        A[i, j] -= li * A[k, j]
                        Ainv[i, j] -= li * Ainv[k, j]
    return True


@njit(cache=True, error_model="numpy")
def _views(work, n):
    """Scratch matrices and vectors of size ``n`` carved out of the work buffer."""
    nn = n * n
    M0 = work[0:nn].reshape((n, n))
    M1 = work[64 : 64 + nn].reshape((n, n))
    M2 = work[128 : 128 + nn].reshape((n, n))
    base = 384
    v0 = work[base : base + n]
    v1 = work[base + 8 : base + 8 + n]
    v2 = work[base + 16 : base + 16 + n]
    v3 = work[base + 24 : base + 24 + n]
    v4 = work[base + 32 : base + 32 + n]
    v5 = work[base + 40 : base + 40 + n]
    v6 = work[base + 48 : base + 48 + n]
    return M0, M1, M2, v0, v1, v2, v3, v4, v5, v6


# ---------------------------------------------------------------------------------------------
# lean solvers: (iterations, status, max|f| at the returned iterate); the iterate goes to `out`
# ---------------------------------------------------------------------------------------------
@njit(cache=True, error_model="numpy")
def newton_dq_solve(Q, C, x0, f_tol, max_iter, x_max, out, work):
    r"""Newton-Raphson on the eight quadratics (Eq. 33), lean.

    Per update: one ``J`` (reused: it is also the ``J`` of the new iterate's ``f`` by Eq. 36), one
    Gaussian elimination. Same control flow as :func:`isolator.kernels.newton_dq_kernel`.
    """
    n = 8
    J, _, _, x, f, xn, fn, dx, _, _ = _views(work, n)
    for i in range(n):
        x[i] = x0[i]
    r = _jac_f(Q, C, x, J, f)
    status = _k.STATUS_MAX_ITER
    it = max_iter
    if not _finite(f):
        status, it = _k.STATUS_NONFINITE, 0
    else:
        for k in range(max_iter):
            if r <= f_tol:
                status, it = _k.STATUS_CONVERGED, k
                break
            for i in range(n):
                dx[i] = f[i]
            if not _gauss_solve8(J, dx):
                status, it = _k.STATUS_SINGULAR, k
                break
            for i in range(n):
                xn[i] = x[i] - dx[i]
            if not _finite(xn):
                status, it = _k.STATUS_NONFINITE, k
                break
            if _max_abs(xn) > x_max:
                status, it = _k.STATUS_DIVERGED, k
                break
            rn = _jac_f(Q, C, xn, J, fn)
            if not _finite(fn):
                status, it = _k.STATUS_NONFINITE, k
                break
            for i in range(n):
                x[i] = xn[i]
                f[i] = fn[i]
            r = rn
        else:
            if r <= f_tol:
                status = _k.STATUS_CONVERGED
    for i in range(n):
        out[i] = x[i]
    return it, status, r


@njit(cache=True, error_model="numpy")
def broyden_paper_solve(Q, C, x0, f_tol, max_iter, x_max, out, work):
    r"""The enhanced Broyden iteration exactly as Eq. 40 prints it, lean.

    ``A_0^{-1} = J(x_0)^{-1}``, ``x_1 = x_0/2 - A_0^{-1} C``; for ``k >= 1`` with ``s = x_k - x_{k-1}``:

    .. math::
        s^T U^{-1} = -\frac{1}{2 s^T s}\Big(s^T + \frac{(s^T x_k)\, s^T}{s^T (x_k - 2 x_{k-1})}\Big),\quad
        A_k^{-1} = A_{k-1}^{-1} - \frac{s\, (s^T U^{-1} A_{k-1}^{-1})}{1 + s^T U^{-1} s},\quad
        x_{k+1} = \tfrac12 x_k - A_k^{-1} C .

    The row ``s^T U^{-1}`` is Eq. 40's ``U^{-1}`` multiplied out and the rank-one product is
    associated as ``s (s^T U^{-1} A^{-1})`` (O(n^2) instead of the O(n^3) of forming
    ``s s^T U^{-1}`` first); both equal the printed expressions in exact arithmetic.
    ``f`` is evaluated only for the eps test (the update never uses it).
    """
    n = 8
    J, Ainv, _, x, f, xn, xprev, s, sU, w = _views(work, n)
    for i in range(n):
        x[i] = x0[i]
        xprev[i] = x0[i]
    r = _jac_f(Q, C, x, J, f)
    status = _k.STATUS_MAX_ITER
    it = max_iter
    if not _finite(f):
        status, it = _k.STATUS_NONFINITE, 0
    elif not _gauss_inverse(J, Ainv):
        status, it = _k.STATUS_SINGULAR, 0
    else:
        for k in range(max_iter):
            if r <= f_tol:
                status, it = _k.STATUS_CONVERGED, k
                break
            if k >= 1:
                ss = 0.0
                sx = 0.0
                sd = 0.0
                for i in range(n):
                    s[i] = x[i] - xprev[i]
                    ss += s[i] * s[i]
                    sx += s[i] * x[i]
                    sd += s[i] * (x[i] - 2.0 * xprev[i])
                c = -(1.0 + sx / sd) / (2.0 * ss)
                den = 1.0
                for i in range(n):
                    sU[i] = c * s[i]
                    den += sU[i] * s[i]
                for j in range(n):  # w = s^T U^-1 A^-1
                    w[j] = 0.0
                for i in range(n):
                    si = sU[i]
                    for j in range(n):
                        w[j] += si * Ainv[i, j]
                ok = True
                for i in range(n):
                    si = s[i] / den
                    for j in range(n):
                        Ainv[i, j] -= si * w[j]
                        if not np.isfinite(Ainv[i, j]):
                            ok = False
                if not ok:
                    status, it = _k.STATUS_NONFINITE, k
                    break
            for i in range(n):
                acc = 0.0
                for j in range(n):
                    acc += Ainv[i, j] * C[j]
                xn[i] = 0.5 * x[i] - acc
            if not _finite(xn):
                status, it = _k.STATUS_NONFINITE, k
                break
            if _max_abs(xn) > x_max:
                status, it = _k.STATUS_DIVERGED, k
                break
            rn = _jac_f(Q, C, xn, J, f)  # the eps test only
            if not _finite(f):
                status, it = _k.STATUS_NONFINITE, k
                break
            for i in range(n):
                xprev[i] = x[i]
                x[i] = xn[i]
            r = rn
        else:
            if r <= f_tol:
                status = _k.STATUS_CONVERGED
    for i in range(n):
        out[i] = x[i]
    return it, status, r


@njit(cache=True, error_model="numpy")
def broyden_solve(Q, C, x0, f_tol, max_iter, x_max, out, work, restart_after=1, skip_tol=1e-12):
    r"""Ours: Broyden's good method on the inverse with skips and restarts, lean.

    Same rule as :func:`isolator.kernels.broyden_kernel`: ``x_{k+1} = x_k - H_k f_k``,
    ``H_{k+1} = H_k + (s - H y)(s^T H) / (s^T H y)``; a fresh ``H = J(x_{k+1})^{-1}`` after
    ``restart_after`` steps that do not reduce ``max|f|``. ``f(x_{k+1})`` is computed through
    ``J(x_{k+1})`` (Eq. 36), which a restart then reuses.
    """
    n = 8
    J, H, _, x, f, xn, fn, dx, Hy, w = _views(work, n)
    for i in range(n):
        x[i] = x0[i]
    r = _jac_f(Q, C, x, J, f)
    status = _k.STATUS_MAX_ITER
    it = max_iter
    if not _finite(f):
        status, it = _k.STATUS_NONFINITE, 0
    elif not _gauss_inverse(J, H):
        status, it = _k.STATUS_SINGULAR, 0
    else:
        bad = 0
        for k in range(max_iter):
            if r <= f_tol:
                status, it = _k.STATUS_CONVERGED, k
                break
            for i in range(n):
                acc = 0.0
                for j in range(n):
                    acc += H[i, j] * f[j]
                dx[i] = -acc
                xn[i] = x[i] + dx[i]
            if not _finite(xn):
                status, it = _k.STATUS_NONFINITE, k
                break
            if _max_abs(xn) > x_max:
                status, it = _k.STATUS_DIVERGED, k
                break
            rn = _jac_f(Q, C, xn, J, fn)
            if not _finite(fn):
                status, it = _k.STATUS_NONFINITE, k
                break
            if rn < r:
                bad = 0
            else:
                bad += 1
            if bad >= restart_after:
                if not _gauss_inverse(J, H):
                    status, it = _k.STATUS_SINGULAR, k
                    break
                bad = 0
            else:
                den = 0.0
                nd = 0.0
                nh = 0.0
                for i in range(n):
                    acc = 0.0
                    for j in range(n):
                        acc += H[i, j] * (fn[j] - f[j])
                    Hy[i] = acc
                    den += dx[i] * acc
                    nd += dx[i] * dx[i]
                    nh += acc * acc
                if abs(den) > skip_tol * np.sqrt(nd) * np.sqrt(nh):
                    for j in range(n):
                        w[j] = 0.0
                    for i in range(n):
                        di = dx[i]
                        for j in range(n):
                            w[j] += di * H[i, j]
                    for i in range(n):
                        ci = (dx[i] - Hy[i]) / den
                        for j in range(n):
                            H[i, j] += ci * w[j]
            for i in range(n):
                x[i] = xn[i]
                f[i] = fn[i]
            r = rn
        else:
            if r <= f_tol:
                status = _k.STATUS_CONVERGED
    for i in range(n):
        out[i] = x[i]
    return it, status, r


@njit(cache=True, error_model="numpy")
def _euler_fj(a, b, lengths, y, f, J, D):
    """Residuals ``|P + R a_i - b_i|^2 - l_i^2`` (Eq. 46, ``R`` by Eq. 17) and their Jacobian; returns ``max|f|``."""
    sa, ca = np.sin(y[3]), np.cos(y[3])
    sb, cb = np.sin(y[4]), np.cos(y[4])
    sg, cg = np.sin(y[5]), np.cos(y[5])
    R00 = cb * cg
    R01 = sa * sb * cg - ca * sg
    R02 = ca * sb * cg + sa * sg
    R10 = cb * sg
    R11 = ca * cg + sa * sb * sg
    R12 = -sa * cg + ca * sb * sg
    R20 = -sb
    R21 = sa * cb
    R22 = ca * cb
    # D[j] = dR / d(alpha, beta, gamma)_j, 3 x 3 each, flattened row-major
    D[0, 0], D[0, 1], D[0, 2] = 0.0, ca * sb * cg + sa * sg, -sa * sb * cg + ca * sg
    D[0, 3], D[0, 4], D[0, 5] = 0.0, -sa * cg + ca * sb * sg, -ca * cg - sa * sb * sg
    D[0, 6], D[0, 7], D[0, 8] = 0.0, ca * cb, -sa * cb
    D[1, 0], D[1, 1], D[1, 2] = -sb * cg, sa * cb * cg, ca * cb * cg
    D[1, 3], D[1, 4], D[1, 5] = -sb * sg, sa * cb * sg, ca * cb * sg
    D[1, 6], D[1, 7], D[1, 8] = -cb, -sa * sb, -ca * sb
    D[2, 0], D[2, 1], D[2, 2] = -cb * sg, -sa * sb * sg - ca * cg, -ca * sb * sg + sa * cg
    D[2, 3], D[2, 4], D[2, 5] = cb * cg, -ca * sg + sa * sb * cg, sa * sg + ca * sb * cg
    D[2, 6], D[2, 7], D[2, 8] = 0.0, 0.0, 0.0
    r = 0.0
    for i in range(6):
        a0, a1, a2 = a[i, 0], a[i, 1], a[i, 2]
        v0 = y[0] + (R00 * a0 + R01 * a1 + R02 * a2) - b[i, 0]
        v1 = y[1] + (R10 * a0 + R11 * a1 + R12 * a2) - b[i, 1]
        v2 = y[2] + (R20 * a0 + R21 * a1 + R22 * a2) - b[i, 2]
        f[i] = (v0 * v0 + v1 * v1 + v2 * v2) - lengths[i] * lengths[i]
        J[i, 0] = 2.0 * v0
        J[i, 1] = 2.0 * v1
        J[i, 2] = 2.0 * v2
        for j in range(3):
            w0 = D[j, 0] * a0 + D[j, 1] * a1 + D[j, 2] * a2
            w1 = D[j, 3] * a0 + D[j, 4] * a1 + D[j, 5] * a2
            w2 = D[j, 6] * a0 + D[j, 7] * a1 + D[j, 8] * a2
            J[i, 3 + j] = 2.0 * (v0 * w0 + v1 * w1 + v2 * w2)
        q = abs(f[i])
        if not (q <= r):
            r = q
    return r


@njit(cache=True, error_model="numpy")
def newton_euler_solve(a, b, lengths, y0, f_tol, max_iter, x_max, out, work):
    """Newton-Raphson on the rotation-matrix model (Sec. 4.4), lean; same control flow as
    :func:`isolator.kernels.newton_euler_kernel`; unknowns ``y = (P, alpha, beta, gamma)``."""
    n = 6
    J, Jn, D, y, f, yn, fn, dy, _, _ = _views(work, n)
    D = work[128:155].reshape((3, 9))
    for i in range(n):
        y[i] = y0[i]
    r = _euler_fj(a, b, lengths, y, f, J, D)
    status = _k.STATUS_MAX_ITER
    it = max_iter
    if not (_finite(f) and _finite(J.ravel())):
        status, it = _k.STATUS_NONFINITE, 0
    else:
        for k in range(max_iter):
            if r <= f_tol:
                status, it = _k.STATUS_CONVERGED, k
                break
            for i in range(n):
                dy[i] = f[i]
            if not _gauss_solve6(J, dy):
                status, it = _k.STATUS_SINGULAR, k
                break
            for i in range(n):
                yn[i] = y[i] - dy[i]
            if not _finite(yn):
                status, it = _k.STATUS_NONFINITE, k
                break
            if _max_abs(yn) > x_max:
                status, it = _k.STATUS_DIVERGED, k
                break
            rn = _euler_fj(a, b, lengths, yn, fn, J, D)
            if not (_finite(fn) and _finite(J.ravel())):
                status, it = _k.STATUS_NONFINITE, k
                break
            for i in range(n):
                y[i] = yn[i]
                f[i] = fn[i]
            r = rn
        else:
            if r <= f_tol:
                status = _k.STATUS_CONVERGED
    for i in range(n):
        out[i] = y[i]
    return it, status, r


@njit(cache=True, error_model="numpy")
def solve_one(method, Q, C, a, b, lengths, x0, f_tol, max_iter, x_max, out, work):
    """Dispatch one lean solve by method code (:data:`METHOD_CODES`); ``x0``/``out`` in the solver's unknowns."""
    if method == _M_NEWTON_DQ:
        return newton_dq_solve(Q, C, x0, f_tol, max_iter, x_max, out, work)
    if method == _M_BROYDEN:
        return broyden_solve(Q, C, x0, f_tol, max_iter, x_max, out, work, 1, 1e-12)
    if method == _M_BROYDEN_PAPER:
        return broyden_paper_solve(Q, C, x0, f_tol, max_iter, x_max, out, work)
    return newton_euler_solve(a, b, lengths, x0, f_tol, max_iter, x_max, out, work)


@njit(cache=True, error_model="numpy")
def time_solves(method, Q, Cs, a, b, L, X0, f_tol, max_iter, x_max, warmup, repeats, out, iters, status, res, ticks):
    """Solve every pose and time it: ``warmup`` untimed solves, then ``repeats`` timed ones; median ticks.

    Parameters
    ----------
    method : int
        Code of :data:`METHOD_CODES`.
    Q : ndarray (8, 8, 8)
    Cs : ndarray (n, 8)
        ``C`` of each pose (dual-quaternion solvers).
    a, b : ndarray (6, 3)
        Joints, mm (``newton_euler``).
    L : ndarray (n, 6)
        Leg lengths, mm (``newton_euler``).
    X0 : ndarray (n, m)
        Initial guesses in the solver's unknowns (``m = 8`` or ``6``).
    out : ndarray (n, m)
        Returned iterates (written).
    iters, status : int64 arrays (n,); res, ticks : float64 arrays (n,)
        Updates, status code, ``max|f|`` at the returned iterate, median ticks per solve (written).
    """
    n = X0.shape[0]
    work = np.empty(WORK_SIZE)
    tk = np.empty(max(repeats, 1))
    for p in range(n):
        for _ in range(warmup):
            solve_one(method, Q, Cs[p], a, b, L[p], X0[p], f_tol, max_iter, x_max, out[p], work)
        it, st, r = 0, 0, 0.0
        for q in range(repeats):
            t0 = read_ticks()
            it, st, r = solve_one(method, Q, Cs[p], a, b, L[p], X0[p], f_tol, max_iter, x_max, out[p], work)
            t1 = read_ticks()
            tk[q] = t1 - t0
        iters[p] = it
        status[p] = st
        res[p] = r
        ticks[p] = np.median(tk[:repeats])


@njit(cache=True, error_model="numpy", parallel=True)
def solve_batch(method, Q, Cs, a, b, L, X0, f_tol, max_iter, x_max, n_blocks, out, iters, status, res):
    """Solve every pose on all threads (``prange`` over ``n_blocks`` contiguous blocks); no timing inside."""
    n = X0.shape[0]
    for blk in prange(n_blocks):
        work = np.empty(WORK_SIZE)
        lo = blk * n // n_blocks
        hi = (blk + 1) * n // n_blocks
        for p in range(lo, hi):
            it, st, r = solve_one(method, Q, Cs[p], a, b, L[p], X0[p], f_tol, max_iter, x_max, out[p], work)
            iters[p] = it
            status[p] = st
            res[p] = r


# ---------------------------------------------------------------------------------------------
# a function of known cost, for checking the timer
# ---------------------------------------------------------------------------------------------
@njit(cache=True, error_model="numpy")
def spin_kernel(n, seed):
    """A dependent chain of ``n`` floating-point multiply-adds (a cost that grows linearly with ``n``)."""
    x = seed
    for _ in range(n):
        x = x * 0.9999999 + 1e-7
    return x


@njit(cache=True, error_model="numpy")
def time_spin(n, repeats, sink):
    """Median ticks of ``repeats`` timed calls of :func:`spin_kernel` ``(n)``; results summed into ``sink[0]``."""
    tk = np.empty(repeats)
    for q in range(repeats):
        t0 = read_ticks()
        sink[0] += spin_kernel(n, sink[0])
        t1 = read_ticks()
        tk[q] = t1 - t0
    return np.median(tk)


# ---------------------------------------------------------------------------------------------
# operation counts of one update (the arithmetic limit beside the measured time)
# ---------------------------------------------------------------------------------------------
def _gauss_flops(n: int) -> int:
    """Flops of Gaussian elimination with one right-hand side (as in :func:`_gauss_solve8`)."""
    elim = sum(1 + (n - k - 1) * (1 + 2 * (n - k - 1) + 2) for k in range(n))  # 1/pivot, l_i, row, rhs
    back = sum(2 * (n - i - 1) + 1 for i in range(n))
    return elim + back


def _gauss_jordan_flops(n: int) -> int:
    """Flops of the Gauss-Jordan inverse of :func:`_gauss_inverse` (dense, no zero skipping)."""
    return n * (1 + 2 * n + (n - 1) * 4 * n)


def flops_per_iteration(method: str, n_dq: int = 8) -> dict[str, int]:
    """Floating-point operations of one update of a lean solver, by part (multiply and add count 1 each).

    Parameters
    ----------
    method : str
        One of :data:`LEAN_METHODS`.
    n_dq : int
        Unknowns of the dual-quaternion system (8).

    Returns
    -------
    dict
        Parts and ``total``; ``broyden`` is counted without restarts (a restart adds
        ``gauss_jordan_inverse``) and ``newton_euler`` counts its 6 sin/cos separately
        (``transcendentals``, not in ``total``).

    Raises
    ------
    ValueError
        Unknown ``method``.
    """
    n = n_dq
    jac = n * n * n * 2  # J[i,k] += x_j Q[i,j,k]
    f_from_j = n * (2 * n + 2)  # dot(J_i, x), *0.5, + C_i
    f_eval = jac + f_from_j
    if method == "newton_dq":
        parts = {"jacobian_and_f_eq36": f_eval, "gauss_solve": _gauss_flops(n), "step": n}
    elif method == "broyden":
        parts = {
            "f_eq36": f_eval,
            "H_times_f_and_step": n * 2 * n + n,
            "y_Hy_den_norms": n + n * 2 * n + 3 * 2 * n + 2,
            "rank_one_update": n * 2 * n + n * (2 + 2 * n),
        }
    elif method == "broyden_paper":
        parts = {
            "s_and_dots": n + 3 * 2 * n + n,
            "sU_and_den": 4 + 3 * n,
            "sU_times_Ainv": n * 2 * n,
            "Ainv_rank_one": n * (1 + 2 * n),
            "x_update": n * (2 * n + 2),
            "f_for_eps_test_only": f_eval,
        }
    elif method == "newton_euler":
        m = 6
        rot = 9 * 3 + 27 * 2  # R and dR/dangles from sin/cos products (approximate)
        legs = m * (3 * 6 + 3 + 6 + 3 + 3 * (3 * 5 + 6))
        parts = {
            "rotation_and_derivatives": rot,
            "f_and_jacobian_6_legs": legs,
            "gauss_solve": _gauss_flops(m),
            "step": m,
        }
        out = dict(parts, total=sum(parts.values()), transcendentals=6)
        return out
    else:
        raise ValueError(f"method must be one of {', '.join(LEAN_METHODS)}; got {method!r}")
    return dict(parts, total=sum(parts.values()))


#: :func:`flops_per_iteration` of every lean solver (8 unknowns).
FLOPS_PER_ITERATION: Mapping[str, Mapping[str, int]] = {m: flops_per_iteration(m) for m in LEAN_METHODS}


def lean_inputs(
    Q: FloatArray, a: FloatArray, b: FloatArray, lengths: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:
    """Contiguous float64 ``(Q, Cs, a, b, L)`` for the lean kernels: ``C_i = |a_i|^2 + |b_i|^2 - l_i^2``, ``C_7 = -1``, ``C_8 = 0``.

    Parameters
    ----------
    Q : ndarray (8, 8, 8)
    a, b : ndarray (6, 3)
        Joints, mm.
    lengths : ndarray (n, 6)
        Leg lengths, mm.
    """
    L = np.ascontiguousarray(np.atleast_2d(np.asarray(lengths, dtype=float)))
    if L.shape[-1] != 6:
        raise ValueError(f"lengths must have shape (n, 6) in mm; got {L.shape}")
    a = np.ascontiguousarray(a, dtype=float)
    b = np.ascontiguousarray(b, dtype=float)
    Cs = np.empty((L.shape[0], 8))
    Cs[:, :6] = np.sum(a * a, axis=1) + np.sum(b * b, axis=1) - L**2
    Cs[:, 6], Cs[:, 7] = -1.0, 0.0
    return np.ascontiguousarray(Q, dtype=float), Cs, a, b, L


def run_method(
    method: str,
    Q: FloatArray,
    Cs: FloatArray,
    a: FloatArray,
    b: FloatArray,
    L: FloatArray,
    X0: FloatArray,
    f_tol: float,
    max_iter: int,
    x_max: float = 1e6,
    *,
    warmup: int = 1,
    repeats: int = 5,
    timed: bool = True,
    n_blocks: int = 0,
) -> dict[str, Any]:
    """Run one lean solver over many poses, timed (:func:`time_solves`) or in parallel (:func:`solve_batch`).

    Parameters
    ----------
    method : str
        One of :data:`LEAN_METHODS`.
    Q, Cs, a, b, L
        From :func:`lean_inputs`.
    X0 : ndarray (n, 8) or (n, 6)
        Initial guesses in the solver's unknowns (``(n, 6)`` Euler ``y`` for ``newton_euler``).
    f_tol, max_iter, x_max
        Termination condition (as :class:`isolator.solvers.TerminationCondition`).
    warmup, repeats : int
        Untimed and timed solves per pose (``timed=True``).
    timed : bool
        Time each pose (one thread) or solve all poses on all threads without timing.
    n_blocks : int
        Blocks of the parallel loop (default: 8 per thread).

    Returns
    -------
    dict
        ``x`` (n, m), ``iterations``, ``status`` (int codes of :mod:`isolator.kernels`),
        ``residual`` and, when timed, ``ticks`` (median per solve).

    Raises
    ------
    ValueError
        Unknown method, bad shapes, ``repeats < 1``.
    """
    if method not in METHOD_CODES:
        raise ValueError(f"method must be one of {', '.join(LEAN_METHODS)}; got {method!r}")
    m = 6 if method == "newton_euler" else 8
    X0 = np.ascontiguousarray(X0, dtype=float)
    if X0.ndim != 2 or X0.shape[1] != m:
        raise ValueError(f"X0 must have shape (n, {m}) for {method}; got {X0.shape}")
    n = X0.shape[0]
    if Cs.shape != (n, 8) or L.shape != (n, 6):
        raise ValueError(f"Cs and L must have shapes ({n}, 8) and ({n}, 6); got {Cs.shape}, {L.shape}")
    if timed and (isinstance(repeats, bool) or int(repeats) < 1):
        raise ValueError(f"repeats must be a positive integer; got {repeats!r}")
    out = np.zeros((n, m))
    iters = np.zeros(n, dtype=np.int64)
    status = np.zeros(n, dtype=np.int64)
    res = np.zeros(n)
    args = (METHOD_CODES[method], Q, Cs, a, b, L, X0, float(f_tol), int(max_iter), float(x_max))
    result: dict[str, Any] = {}
    if timed:
        ticks = np.zeros(n)
        time_solves(*args, int(warmup), int(repeats), out, iters, status, res, ticks)
        result["ticks"] = ticks
    else:
        import numba

        nb = int(n_blocks) if n_blocks else 8 * numba.get_num_threads()
        solve_batch(*args, max(1, min(nb, n)), out, iters, status, res)
    result.update(x=out, iterations=iters, status=status, residual=res)
    return result


def warm_up(methods: Sequence[str] = LEAN_METHODS, parallel: bool = False) -> None:
    """Compile (or load from cache) the timed and, optionally, the parallel kernels on a tiny problem."""
    from .geometry import load_geometry
    from .model import quadratic_system
    from .solvers import paper_initial_guess

    g = load_geometry("paper_table")
    Q, C = quadratic_system(g, np.full(6, 160.0))
    Qc, Cs, a, b, L = lean_inputs(Q, g.a, g.b, np.full((1, 6), 160.0))
    x0 = paper_initial_guess()[None, :]
    y0 = np.array([[9.0, 4.0, 90.0, 0.2, 0.3, -0.2]])
    for mth in methods:
        X0 = y0 if mth == "newton_euler" else x0
        run_method(mth, Qc, Cs, a, b, L, X0, 1e-4, 5, warmup=1, repeats=1)
        if parallel:
            run_method(mth, Qc, Cs, a, b, L, X0, 1e-4, 5, timed=False)
