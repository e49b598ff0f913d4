r"""The compiled forward-kinematics driver (numba): the public API's ``backend="numba"``, the traces of
Figs. 9-11 and the timing study all run this one driver.

:func:`_make_driver` is the one loop of every compiled method, with the control flow of the NumPy
reference :func:`isolator.fk.reference.drive` (residual test ``max|f| <= f_tol`` before every update,
iteration limit, NaN/inf guard, divergence guard ``max|x| > x_max``, singular pivot) and the update
rules of :mod:`isolator.fk.reference`; it is specialised at compile time per method (``code`` of
:mod:`isolator.fk.methods`) and per trace flag, so the untraced driver the timing study runs has no
trace code at all. ``f`` and ``J`` are written once per model:

* dual quaternions (Eqs. 32, 35, 36): :func:`jac_f`, dense ``J[i, k] = sum_j x_j Q[i, j, k]`` and
  ``f = J(x) x / 2 + C`` (Eq. 36), so an ``f`` evaluation costs one ``J`` evaluation plus 8 dot
  products for **every** dual-quaternion method (for this quadratic system the function value is not
  cheaper than the Jacobian, which is what decides claim F4);
* the rotation-matrix model (Eqs. 17, 46): :func:`euler_fj`, ``f`` and ``J`` in one pass, 6 x 6.

Linear solves and inverses are one hand-written Gaussian elimination with partial pivoting
(:func:`_make_gauss_solve`, :func:`_gauss_inverse`; an exactly zero pivot is singular, as LAPACK's
getrf). The driver allocates nothing: scratch space is a caller-owned work buffer of
:data:`WORK_SIZE` floats. Its iterates agree with the reference to rounding (checked iterate by
iterate in ``tests/fk/test_compiled.py``). Conventions are in ``docs/equations.md``.

References
----------
Zheng et al. (2023), Eqs. 17, 32-36, 40, 46; Sec. 4.3-4.5.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numba import njit, prange
from numpy.typing import ArrayLike, NDArray

from . import methods as M

FloatArray = NDArray[np.float64]

__all__ = [
    "WORK_SIZE",
    "jac_f",
    "euler_fj",
    "batch_inputs",
    "solve_one",
    "solve_batch",
    "solve_traced",
    "solve_many",
    "solve_sequence",
]

#: Length of the float64 work buffer of the driver: three 8 x 8 matrices, eight 8-vectors.
WORK_SIZE = 6 * 64 + 8 * 8

_NEWTON_DQ = M.METHOD_CODES["newton_dq"]
_BROYDEN = M.METHOD_CODES["broyden"]
_BROYDEN_PAPER = M.METHOD_CODES["broyden_paper"]
_NEWTON_EULER = M.METHOD_CODES["newton_euler"]


# ---------------------------------------------------------------------------------------------
# guards: max|v_i| and finiteness
# ---------------------------------------------------------------------------------------------
@njit(cache=True, error_model="numpy")
def _max_abs(v):  # type: ignore[no-untyped-def]
    r = 0.0
    for i in range(v.shape[0]):
        a = abs(v[i])
        if not (a <= r):
            r = a
    return r


@njit(cache=True, error_model="numpy")
def _finite(v):  # type: ignore[no-untyped-def]
    for i in range(v.shape[0]):
        if not np.isfinite(v[i]):
            return False
    return True


# ---------------------------------------------------------------------------------------------
# f and J, once per model
# ---------------------------------------------------------------------------------------------
@njit(cache=True, error_model="numpy")
def jac_f(Q, C, x, J, f):  # type: ignore[no-untyped-def]
    """``J = x^T Q`` (Eq. 35) and ``f = J x / 2 + C`` (Eq. 36) in place; returns ``max|f|`` (NaN-propagating).

    The size is the literal 8 of the dual-quaternion system of Eq. 32, so the compiler unrolls and
    vectorises.
    """
    n = 8
    for i in range(n):
        for k in range(n):
            J[i, k] = 0.0
        for j in range(n):
            xj = x[j]
            for k in range(n):
                J[i, k] += xj * Q[i, j, k]
    for i in range(n):
        acc = 0.0
        for k in range(n):
            acc += J[i, k] * x[k]
        f[i] = 0.5 * acc + C[i]
    return _max_abs(f)


@njit(cache=True, error_model="numpy")
def euler_fj(a, b, lengths, y, f, J, D):  # type: ignore[no-untyped-def]
    """Residuals ``|P + R a_i - b_i|^2 - l_i^2`` (Eq. 46, ``R`` by Eq. 17) and their Jacobian; returns ``max|f|``.

    The arithmetic of :func:`isolator.fk.euler.euler_leg_residual` and
    :func:`isolator.fk.euler.euler_leg_jacobian` in one pass; ``D`` (3, 9) is scratch for ``dR``.
    """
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
    return _max_abs(f)


# ---------------------------------------------------------------------------------------------
# linear algebra: Gaussian elimination with partial pivoting
# ---------------------------------------------------------------------------------------------
@njit(cache=True, error_model="numpy")
def _pivot_row(A, k, n):  # type: ignore[no-untyped-def]
    """Partial pivoting: the row ``p >= k`` of the largest ``|A[p, k]|`` (the first of equals); ``-1`` if it is 0 or NaN."""
    p = k
    m = abs(A[k, k])
    for i in range(k + 1, n):
        a = abs(A[i, k])
        if a > m:
            m = a
            p = i
    if not (m > 0.0):
        return -1
    return p


def _make_gauss_solve(n: int) -> Any:
    """The ``n x n`` solver ``b <- A^{-1} b`` (``A`` destroyed); ``n`` is a compile-time constant (unrolled)."""

    @njit(cache=True, error_model="numpy")
    def gauss_solve(A, b):  # type: ignore[no-untyped-def]
        """Gaussian elimination with partial pivoting; False for an exactly zero (or NaN) pivot (LAPACK getrf's ``info > 0``)."""
        for k in range(n):
            p = _pivot_row(A, k, n)
            if p < 0:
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

    return gauss_solve


_gauss_solve8 = _make_gauss_solve(8)
_gauss_solve6 = _make_gauss_solve(6)


@njit(cache=True, error_model="numpy")
def _gauss_inverse(A, Ainv):  # type: ignore[no-untyped-def]
    """``Ainv <- A^{-1}`` (8 x 8) by Gauss-Jordan elimination with partial pivoting; ``A`` is destroyed."""
    n = 8
    for i in range(n):
        for j in range(n):
            Ainv[i, j] = 1.0 if i == j else 0.0
    for k in range(n):
        p = _pivot_row(A, k, n)
        if p < 0:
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


# ---------------------------------------------------------------------------------------------
# the driver
# ---------------------------------------------------------------------------------------------
def _make_driver(method: int, traced: bool) -> Any:
    """The compiled driver of one method (a code of :data:`isolator.fk.methods.METHOD_CODES`).

    ``drive(Q, C, a, b, lengths, x0, f_tol, max_iter, x_max, restart_after, skip_tol, out, work,
    trace) -> (iterations, status, max|f| at the returned iterate)``; the returned iterate goes to
    ``out``. ``x0``/``out`` are in the method's unknowns (``x``, 8, or ``y``, 6). With ``traced``,
    row ``k`` of ``trace`` (``(max_iter + 1, n + 1)``) receives ``x_k`` and ``max|f(x_k)|``; without,
    ``trace`` is never touched (the code is not compiled in). ``method`` and ``traced`` are
    compile-time constants, so every specialisation contains only its own update rule.
    """
    euler = method == _NEWTON_EULER
    newton = method in (_NEWTON_DQ, _NEWTON_EULER)
    paper = method == _BROYDEN_PAPER
    good = method == _BROYDEN
    n = 6 if euler else 8

    @njit(cache=True, error_model="numpy")
    def drive(Q, C, a, b, lengths, x0, f_tol, max_iter, x_max, restart_after, skip_tol, out, work, trace):  # type: ignore[no-untyped-def]
        nn = n * n
        J = work[0:nn].reshape((n, n))
        A = work[64 : 64 + nn].reshape((n, n))  # A_k^{-1} (Eq. 40) or H_k (Broyden)
        D = work[128:155].reshape((3, 9))
        v = work[384:448]
        x, f, xn, fn = v[0:n], v[8 : 8 + n], v[16 : 16 + n], v[24 : 24 + n]
        dx, u, w, xprev = v[32 : 32 + n], v[40 : 40 + n], v[48 : 48 + n], v[56 : 56 + n]
        for i in range(n):
            x[i] = x0[i]
            if paper:
                xprev[i] = x0[i]
        if euler:
            r = euler_fj(a, b, lengths, x, f, J, D)
            ok = _finite(f) and _finite(J.ravel())
        else:
            r = jac_f(Q, C, x, J, f)
            ok = _finite(f)
        if traced:
            for i in range(n):
                trace[0, i] = x[i]
            trace[0, n] = r
        status = M.STATUS_MAX_ITER
        it = max_iter
        if not ok:
            status, it = M.STATUS_NONFINITE, 0
        elif (paper or good) and not _gauss_inverse(J, A):
            status, it = M.STATUS_SINGULAR, 0
        else:
            bad = 0
            for k in range(max_iter):
                if r <= f_tol:
                    status, it = M.STATUS_CONVERGED, k
                    break
                # ---- the update rule: x_{k+1} into xn
                if newton:  # Eq. 33 / Sec. 4.4
                    for i in range(n):
                        dx[i] = f[i]
                    solved = _gauss_solve6(J, dx) if euler else _gauss_solve8(J, dx)
                    if not solved:
                        status, it = M.STATUS_SINGULAR, k
                        break
                    for i in range(n):
                        xn[i] = x[i] - dx[i]
                elif paper:  # Eq. 40; s^T U^-1 multiplied out, the rank-one product as s (s^T U^-1 A^-1)
                    if k >= 1:
                        ss = 0.0
                        sx = 0.0
                        sd = 0.0
                        for i in range(n):
                            dx[i] = x[i] - xprev[i]
                            ss += dx[i] * dx[i]
                            sx += dx[i] * x[i]
                            sd += dx[i] * (x[i] - 2.0 * xprev[i])
                        c = -(1.0 + sx / sd) / (2.0 * ss)
                        den = 1.0
                        for i in range(n):
                            u[i] = c * dx[i]
                            den += u[i] * dx[i]
                        for j in range(n):  # w = s^T U^-1 A^-1
                            w[j] = 0.0
                        for i in range(n):
                            si = u[i]
                            for j in range(n):
                                w[j] += si * A[i, j]
                        fin = True
                        for i in range(n):
                            si = dx[i] / den
                            for j in range(n):
                                A[i, j] -= si * w[j]
                                if not np.isfinite(A[i, j]):
                                    fin = False
                        if not fin:
                            status, it = M.STATUS_NONFINITE, k
                            break
                    for i in range(n):
                        acc = 0.0
                        for j in range(n):
                            acc += A[i, j] * C[j]
                        xn[i] = 0.5 * x[i] - acc
                else:  # Broyden, ours: x_{k+1} = x_k - H_k f_k
                    for i in range(n):
                        acc = 0.0
                        for j in range(n):
                            acc += A[i, j] * f[j]
                        dx[i] = -acc
                        xn[i] = x[i] + dx[i]
                # ---- the guards
                if not _finite(xn):
                    status, it = M.STATUS_NONFINITE, k
                    break
                if _max_abs(xn) > x_max:
                    status, it = M.STATUS_DIVERGED, k
                    break
                if euler:
                    rn = euler_fj(a, b, lengths, xn, fn, J, D)
                    ok = _finite(fn) and _finite(J.ravel())
                else:
                    rn = jac_f(Q, C, xn, J, fn)  # broyden_paper: for the eps test only
                    ok = _finite(fn)
                if not ok:
                    status, it = M.STATUS_NONFINITE, k
                    break
                if good:  # restart (fresh J(x_{k+1})^-1, J from jac_f above) or the rank-one update
                    if rn < r:
                        bad = 0
                    else:
                        bad += 1
                    if bad >= restart_after:
                        if not _gauss_inverse(J, A):
                            status, it = M.STATUS_SINGULAR, k
                            break
                        bad = 0
                    else:
                        den = 0.0
                        nd = 0.0
                        nh = 0.0
                        for i in range(n):
                            acc = 0.0
                            for j in range(n):
                                acc += A[i, j] * (fn[j] - f[j])
                            u[i] = acc
                            den += dx[i] * acc
                            nd += dx[i] * dx[i]
                            nh += acc * acc
                        if abs(den) > skip_tol * np.sqrt(nd) * np.sqrt(nh):
                            for j in range(n):
                                w[j] = 0.0
                            for i in range(n):
                                di = dx[i]
                                for j in range(n):
                                    w[j] += di * A[i, j]
                            for i in range(n):
                                ci = (dx[i] - u[i]) / den
                                for j in range(n):
                                    A[i, j] += ci * w[j]
                # ---- accept x_{k+1}
                if paper:
                    for i in range(n):
                        xprev[i] = x[i]
                for i in range(n):
                    x[i] = xn[i]
                    f[i] = fn[i]
                r = rn
                if traced:
                    for i in range(n):
                        trace[k + 1, i] = x[i]
                    trace[k + 1, n] = r
            else:
                if r <= f_tol:
                    status = M.STATUS_CONVERGED
        for i in range(n):
            out[i] = x[i]
        return it, status, r

    return drive


_drive_newton_dq = _make_driver(_NEWTON_DQ, False)
_drive_broyden = _make_driver(_BROYDEN, False)
_drive_broyden_paper = _make_driver(_BROYDEN_PAPER, False)
_drive_newton_euler = _make_driver(_NEWTON_EULER, False)
_TRACED = {code: _make_driver(code, True) for code in M.METHOD_CODES.values()}


def batch_inputs(
    Q: ArrayLike, a: ArrayLike, b: ArrayLike, lengths: ArrayLike
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:
    """Contiguous float64 ``(Q, Cs, a, b, L)`` for many poses: ``C_i = |a_i|^2 + |b_i|^2 - l_i^2``, ``C_7 = -1``, ``C_8 = 0`` (Eq. 32).

    Parameters
    ----------
    Q : array_like (8, 8, 8)
        Of :func:`isolator.model.quadratic.quadratic_system` (it depends on the joints only).
    a, b : array_like (6, 3)
        Joints, mm.
    lengths : array_like (n, 6)
        Leg lengths, mm.
    """
    L = np.ascontiguousarray(np.atleast_2d(np.asarray(lengths, dtype=float)))
    if L.shape[-1] != 6 or L.ndim != 2:
        raise ValueError(f"lengths must have shape (n, 6) in mm; got {L.shape}")
    a = np.ascontiguousarray(a, dtype=float)
    b = np.ascontiguousarray(b, dtype=float)
    Cs = np.empty((L.shape[0], 8))
    Cs[:, :6] = np.sum(a * a, axis=1) + np.sum(b * b, axis=1) - L**2
    Cs[:, 6], Cs[:, 7] = -1.0, 0.0
    return np.ascontiguousarray(Q, dtype=float), Cs, a, b, L


def solve_traced(
    method: str,
    Q: ArrayLike,
    C: ArrayLike,
    a: ArrayLike,
    b: ArrayLike,
    lengths: ArrayLike,
    x0: ArrayLike,
    f_tol: float,
    max_iter: int,
    x_max: float,
    restart_after: int = 1,
    skip_tol: float = 1e-12,
) -> tuple[int, int, FloatArray, FloatArray]:
    """One compiled solve recording every iterate (what ``forward_kinematics(backend="numba")`` runs).

    Parameters
    ----------
    method : str
        One of :data:`isolator.fk.methods.COMPILED_METHODS`.
    Q, C : array_like
        The system of Eq. 32 (dual-quaternion methods).
    a, b, lengths : array_like
        Joints (6, 3) and leg lengths (6,), mm (``newton_euler``).
    x0 : array_like
        Initial guess in the method's unknowns (``x`` (8,), or ``y`` (6,) for ``newton_euler``).
    f_tol, max_iter, x_max
        As :class:`isolator.fk.reference.TerminationCondition`.
    restart_after, skip_tol
        Of ``broyden`` (:class:`isolator.fk.reference.Broyden`).

    Returns
    -------
    iterations : int
    status : int
        A status code of :mod:`isolator.fk.methods`.
    iterates : ndarray, shape (iterations + 1, n)
    history : ndarray, shape (iterations + 1,)
        ``max|f|`` at every iterate.
    """
    if method not in M.METHOD_CODES:
        raise ValueError(f"method must be one of {', '.join(M.COMPILED_METHODS)}; got {method!r}")
    code = M.METHOD_CODES[method]
    n = 6 if M.REGISTRY[method].unknowns == "euler" else 8
    x0 = np.ascontiguousarray(x0, dtype=float)
    if x0.shape != (n,):
        raise ValueError(f"x0 must have shape ({n},) for {method}; got {x0.shape}")
    trace = np.full((int(max_iter) + 1, n + 1), np.nan)
    out = np.empty(n)
    it, st, _ = _TRACED[code](
        np.ascontiguousarray(Q, dtype=float), np.ascontiguousarray(C, dtype=float),
        np.ascontiguousarray(a, dtype=float), np.ascontiguousarray(b, dtype=float),
        np.ascontiguousarray(lengths, dtype=float), x0, float(f_tol), int(max_iter), float(x_max),
        int(restart_after), float(skip_tol), out, np.empty(WORK_SIZE), trace,
    )  # fmt: skip
    it = int(it)
    return it, int(st), trace[: it + 1, :n].copy(), trace[: it + 1, n].copy()


# ---------------------------------------------------------------------------------------------
# the lean API (``forward_kinematics(trace=False)``) and the batch (``forward_kinematics_batch``)
# ---------------------------------------------------------------------------------------------
@njit(cache=True, error_model="numpy")
def _solve_opts(method, Q, C, a, b, lengths, x0, f_tol, max_iter, x_max, restart_after, skip_tol, out, work):  # type: ignore[no-untyped-def]
    """:func:`solve_one` with the ``broyden`` options ``restart_after``, ``skip_tol`` passed through."""
    no_trace = work[:0].reshape((0, 9))  # untraced drivers never touch it
    args = (Q, C, a, b, lengths, x0, f_tol, max_iter, x_max, restart_after, skip_tol, out, work, no_trace)
    if method == _NEWTON_DQ:
        return _drive_newton_dq(*args)
    if method == _BROYDEN:
        return _drive_broyden(*args)
    if method == _BROYDEN_PAPER:
        return _drive_broyden_paper(*args)
    return _drive_newton_euler(*args)


@njit(cache=True, error_model="numpy", parallel=True)
def solve_many(method, Q, Cs, a, b, L, X0, f_tol, max_iter, x_max, restart_after, skip_tol, n_blocks, out, iters, status, res):  # type: ignore[no-untyped-def]  # fmt: skip
    """Every pose from its own ``X0[p]``, ``prange`` over ``n_blocks`` contiguous blocks of poses."""
    n = X0.shape[0]
    for blk in prange(n_blocks):
        work = np.empty(WORK_SIZE)
        lo = blk * n // n_blocks
        hi = (blk + 1) * n // n_blocks
        for p in range(lo, hi):
            it, st, r = _solve_opts(
                method, Q, Cs[p], a, b, L[p], X0[p], f_tol, max_iter, x_max, restart_after, skip_tol, out[p], work
            )
            iters[p] = it
            status[p] = st
            res[p] = r


@njit(cache=True, error_model="numpy")
def solve_sequence(method, Q, Cs, a, b, L, X0, f_tol, max_iter, x_max, restart_after, skip_tol, out, iters, status, res):  # type: ignore[no-untyped-def]  # fmt: skip
    """A trajectory, in order: pose ``p`` starts from the answer of pose ``p - 1`` when that one passed the
    residual test, else from its own ``X0[p]`` (pose 0 always from ``X0[0]``)."""
    work = np.empty(WORK_SIZE)
    x0 = np.empty(X0.shape[1])
    for p in range(X0.shape[0]):
        if p > 0 and status[p - 1] == M.STATUS_CONVERGED:
            for i in range(x0.shape[0]):
                x0[i] = out[p - 1, i]
        else:
            for i in range(x0.shape[0]):
                x0[i] = X0[p, i]
        it, st, r = _solve_opts(
            method, Q, Cs[p], a, b, L[p], x0, f_tol, max_iter, x_max, restart_after, skip_tol, out[p], work
        )
        iters[p] = it
        status[p] = st
        res[p] = r


@njit(cache=True, error_model="numpy")
def solve_one(method, Q, C, a, b, lengths, x0, f_tol, max_iter, x_max, out, work):  # type: ignore[no-untyped-def]
    """One untraced solve by method code (:data:`isolator.fk.methods.METHOD_CODES`); ``broyden`` with its defaults.

    ``x0``/``out`` in the method's unknowns; returns ``(iterations, status, max|f|)``.
    """
    return _solve_opts(method, Q, C, a, b, lengths, x0, f_tol, max_iter, x_max, 1, 1e-12, out, work)


def solve_batch(method, Q, Cs, a, b, L, X0, f_tol, max_iter, x_max, n_blocks, out, iters, status, res):  # type: ignore[no-untyped-def]
    """Solve every pose on all threads (:func:`solve_many`, ``broyden`` with its defaults); no timing inside."""
    solve_many(method, Q, Cs, a, b, L, X0, f_tol, max_iter, x_max, 1, 1e-12, n_blocks, out, iters, status, res)
