r"""Compiled (numba ``@njit(cache=True)``) kernels of the forward-kinematics solvers.

Each kernel is the loop of one solver of :mod:`isolator.solvers` with no Python objects inside:
plain float arrays in, plain arrays and integers out. They reproduce the iterates of the NumPy
reference implementations (:func:`isolator.solvers.newton_dq` etc., ``backend="numpy"``) to
rounding (checked in ``tests/test_solvers.py``); the readable definition of every update rule is the
reference, this module only makes it fast.

Conventions
-----------
* Dual-quaternion unknowns ``x = (q_r1, q_r2, q_r3, q_r0, q_d1, q_d2, q_d3, q_d0)``, vector parts
  first, scalar last; ``f(x) = x^T Q x / 2 + C`` (Eq. 32), ``J(x)`` rows ``x^T Q_i`` (Eq. 35).
* Euler unknowns ``y = (P_x, P_y, P_z, alpha, beta, gamma)`` (mm, radians), ``R`` by Eq. 17.

Common signature of the outputs
-------------------------------
``(x, iterations, history, iterates, status, extra)``:

``x``
    The returned iterate (the last one the run accepted, always finite).
``iterations``
    Number of updates performed; ``x == iterates[iterations]``.
``history``
    ``max |f_i|`` at ``iterates[0..iterations]`` (length ``max_iter + 1``; entries past
    ``iterations`` are NaN).
``iterates``
    ``(max_iter + 1, n)``; rows past ``iterations`` are NaN.
``status``
    One of the ``STATUS_*`` codes below.
``extra``
    Integer counters of the variant (``broyden``: ``[restarts, skipped updates]``; otherwise zeros).

References
----------
Zheng et al. (2023), Eqs. 17, 32-35, 40.
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = [
    "STATUS_CONVERGED",
    "STATUS_MAX_ITER",
    "STATUS_DIVERGED",
    "STATUS_NONFINITE",
    "STATUS_SINGULAR",
    "STATUS_NAMES",
    "newton_dq_kernel",
    "broyden_paper_kernel",
    "broyden_kernel",
    "newton_euler_kernel",
]

STATUS_CONVERGED = 0  # residual test max|f| <= f_tol passed
STATUS_MAX_ITER = 1  # iteration limit reached
STATUS_DIVERGED = 2  # max|x| exceeded x_max
STATUS_NONFINITE = 3  # the step or the residual became NaN/inf
STATUS_SINGULAR = 4  # the linear solve / inversion failed (exactly singular matrix)
STATUS_NAMES = ("converged", "max_iter", "diverged", "nonfinite", "singular")


@njit(cache=True)
def _residual(Q, C, x):
    m = Q.shape[0]
    n = x.shape[0]
    f = np.empty(m)
    for i in range(m):
        acc = 0.0
        for j in range(n):  # flat accumulation: the order numpy.einsum uses in model.residual
            for k in range(n):
                acc += x[j] * Q[i, j, k] * x[k]
        f[i] = 0.5 * acc + C[i]
    return f


@njit(cache=True)
def _jacobian(Q, x):
    m = Q.shape[0]
    n = x.shape[0]
    J = np.zeros((m, n))
    for i in range(m):
        for k in range(n):
            acc = 0.0
            for j in range(n):
                acc += x[j] * Q[i, j, k]
            J[i, k] = acc
    return J


@njit(cache=True)
def _max_abs(v):
    out = 0.0
    for i in range(v.shape[0]):
        a = abs(v[i])
        if not (a <= out):  # also propagates NaN
            out = a
    return out


@njit(cache=True)
def _all_finite(v):
    for i in range(v.size):
        if not np.isfinite(v.flat[i]):
            return False
    return True


@njit(cache=True)
def _alloc(max_iter, n):
    hist = np.full(max_iter + 1, np.nan)
    its = np.full((max_iter + 1, n), np.nan)
    return hist, its


@njit(cache=True)
def _solve(A, b):
    """Solve ``A z = b``; returns (z, ok). ok is False for an exactly singular matrix."""
    try:
        z = np.linalg.solve(A, b)
    except Exception:  # noqa: BLE001  (numba raises LinAlgError for a zero pivot)
        return np.zeros(b.shape[0]), False
    return z, True


@njit(cache=True)
def _inv(A):
    try:
        Ai = np.ascontiguousarray(np.linalg.inv(A))
    except Exception:  # noqa: BLE001
        return np.zeros((A.shape[0], A.shape[1])), False
    return Ai, True


@njit(cache=True)
def newton_dq_kernel(Q, C, x0, f_tol, max_iter, x_max):
    """Newton-Raphson on the eight quadratics (Eq. 33): ``x_{k+1} = x_k - J(x_k)^{-1} f(x_k)``."""
    n = x0.shape[0]
    hist, its = _alloc(max_iter, n)
    extra = np.zeros(2, dtype=np.int64)
    x = x0.copy()
    f = _residual(Q, C, x)
    hist[0] = _max_abs(f)
    its[0] = x
    if not _all_finite(f):
        return x, 0, hist, its, STATUS_NONFINITE, extra
    for k in range(max_iter):
        if hist[k] <= f_tol:
            return x, k, hist, its, STATUS_CONVERGED, extra
        dx, ok = _solve(_jacobian(Q, x), f)
        if not ok:
            return x, k, hist, its, STATUS_SINGULAR, extra
        xn = x - dx
        if not _all_finite(xn):
            return x, k, hist, its, STATUS_NONFINITE, extra
        if _max_abs(xn) > x_max:
            return x, k, hist, its, STATUS_DIVERGED, extra
        fn = _residual(Q, C, xn)
        if not _all_finite(fn):
            return x, k, hist, its, STATUS_NONFINITE, extra
        x = xn
        f = fn
        hist[k + 1] = _max_abs(f)
        its[k + 1] = x
    if hist[max_iter] <= f_tol:
        return x, max_iter, hist, its, STATUS_CONVERGED, extra
    return x, max_iter, hist, its, STATUS_MAX_ITER, extra


@njit(cache=True)
def broyden_paper_kernel(Q, C, x0, f_tol, max_iter, x_max):
    """The enhanced Broyden iteration exactly as Eq. 40 prints it.

    ``A_0^{-1} = J(x_0)^{-1}``, ``x_1 = x_0/2 - A_0^{-1} C``; for ``k >= 1``:
    ``U^{-1} = -(E + x_k s_k^T / (s_k^T (x_k - 2 x_{k-1}))) / (2 s_k^T s_k)``,
    ``A_k^{-1} = A_{k-1}^{-1} - s_k s_k^T U^{-1} A_{k-1}^{-1} / (1 + s_k^T U^{-1} s_k)``,
    ``x_{k+1} = x_k/2 - A_k^{-1} C``. ``f`` is evaluated only for the convergence test.
    """
    n = x0.shape[0]
    hist, its = _alloc(max_iter, n)
    extra = np.zeros(2, dtype=np.int64)
    x = x0.copy()
    f = _residual(Q, C, x)
    hist[0] = _max_abs(f)
    its[0] = x
    if not _all_finite(f):
        return x, 0, hist, its, STATUS_NONFINITE, extra
    Ainv, ok = _inv(_jacobian(Q, x))
    if not ok:
        return x, 0, hist, its, STATUS_SINGULAR, extra
    xprev = x.copy()
    eye = np.eye(n)
    for k in range(max_iter):
        if hist[k] <= f_tol:
            return x, k, hist, its, STATUS_CONVERGED, extra
        if k >= 1:
            s = x - xprev
            Uinv = -(eye + np.outer(x, s) / (s @ (x - 2.0 * xprev))) / (2.0 * (s @ s))
            sU = s @ Uinv
            den = 1.0 + sU @ s
            Ainv = Ainv - np.outer(s, sU) @ Ainv / den
            if not _all_finite(Ainv):
                return x, k, hist, its, STATUS_NONFINITE, extra
        xn = 0.5 * x - Ainv @ C
        if not _all_finite(xn):
            return x, k, hist, its, STATUS_NONFINITE, extra
        if _max_abs(xn) > x_max:
            return x, k, hist, its, STATUS_DIVERGED, extra
        fn = _residual(Q, C, xn)  # convergence test only; the update never uses f
        if not _all_finite(fn):
            return x, k, hist, its, STATUS_NONFINITE, extra
        xprev = x
        x = xn
        hist[k + 1] = _max_abs(fn)
        its[k + 1] = x
    if hist[max_iter] <= f_tol:
        return x, max_iter, hist, its, STATUS_CONVERGED, extra
    return x, max_iter, hist, its, STATUS_MAX_ITER, extra


@njit(cache=True)
def broyden_kernel(Q, C, x0, f_tol, max_iter, x_max, restart_after, skip_tol):
    """Our Broyden ("good") iteration on the inverse with restarts; see :func:`isolator.solvers.broyden`."""
    n = x0.shape[0]
    hist, its = _alloc(max_iter, n)
    extra = np.zeros(2, dtype=np.int64)
    x = x0.copy()
    f = _residual(Q, C, x)
    hist[0] = _max_abs(f)
    its[0] = x
    if not _all_finite(f):
        return x, 0, hist, its, STATUS_NONFINITE, extra
    H, ok = _inv(_jacobian(Q, x))
    if not ok:
        return x, 0, hist, its, STATUS_SINGULAR, extra
    bad = 0
    for k in range(max_iter):
        if hist[k] <= f_tol:
            return x, k, hist, its, STATUS_CONVERGED, extra
        dx = -(H @ f)
        xn = x + dx
        if not _all_finite(xn):
            return x, k, hist, its, STATUS_NONFINITE, extra
        if _max_abs(xn) > x_max:
            return x, k, hist, its, STATUS_DIVERGED, extra
        fn = _residual(Q, C, xn)
        if not _all_finite(fn):
            return x, k, hist, its, STATUS_NONFINITE, extra
        rn = _max_abs(fn)
        if rn < hist[k]:
            bad = 0
        else:
            bad += 1
        if bad >= restart_after:
            H, ok = _inv(_jacobian(Q, xn))
            if not ok:
                return x, k, hist, its, STATUS_SINGULAR, extra
            bad = 0
            extra[0] += 1
        else:
            y = fn - f
            Hy = H @ y
            den = dx @ Hy
            if abs(den) > skip_tol * np.sqrt(dx @ dx) * np.sqrt(Hy @ Hy):
                H = H + np.outer(dx - Hy, dx @ H) / den
            else:
                extra[1] += 1
        x = xn
        f = fn
        hist[k + 1] = rn
        its[k + 1] = x
    if hist[max_iter] <= f_tol:
        return x, max_iter, hist, its, STATUS_CONVERGED, extra
    return x, max_iter, hist, its, STATUS_MAX_ITER, extra


@njit(cache=True)
def _euler_system(a, b, lengths, y):
    """Residuals ``|P + R a_i - b_i|^2 - l_i^2`` and their Jacobian w.r.t. ``(P, alpha, beta, gamma)``."""
    sa, ca = np.sin(y[3]), np.cos(y[3])
    sb, cb = np.sin(y[4]), np.cos(y[4])
    sg, cg = np.sin(y[5]), np.cos(y[5])
    R = np.empty((3, 3))
    R[0, 0] = cb * cg
    R[0, 1] = sa * sb * cg - ca * sg
    R[0, 2] = ca * sb * cg + sa * sg
    R[1, 0] = cb * sg
    R[1, 1] = ca * cg + sa * sb * sg
    R[1, 2] = -sa * cg + ca * sb * sg
    R[2, 0] = -sb
    R[2, 1] = sa * cb
    R[2, 2] = ca * cb
    D = np.zeros((3, 3, 3))
    # d R / d alpha
    D[0, 0, 1] = ca * sb * cg + sa * sg
    D[0, 0, 2] = -sa * sb * cg + ca * sg
    D[0, 1, 1] = -sa * cg + ca * sb * sg
    D[0, 1, 2] = -ca * cg - sa * sb * sg
    D[0, 2, 1] = ca * cb
    D[0, 2, 2] = -sa * cb
    # d R / d beta
    D[1, 0, 0] = -sb * cg
    D[1, 0, 1] = sa * cb * cg
    D[1, 0, 2] = ca * cb * cg
    D[1, 1, 0] = -sb * sg
    D[1, 1, 1] = sa * cb * sg
    D[1, 1, 2] = ca * cb * sg
    D[1, 2, 0] = -cb
    D[1, 2, 1] = -sa * sb
    D[1, 2, 2] = -ca * sb
    # d R / d gamma
    D[2, 0, 0] = -cb * sg
    D[2, 0, 1] = -sa * sb * sg - ca * cg
    D[2, 0, 2] = -ca * sb * sg + sa * cg
    D[2, 1, 0] = cb * cg
    D[2, 1, 1] = -ca * sg + sa * sb * cg
    D[2, 1, 2] = sa * sg + ca * sb * cg
    f = np.empty(6)
    J = np.empty((6, 6))
    for i in range(6):
        v = np.empty(3)
        for r in range(3):
            v[r] = y[r] + (R[r, 0] * a[i, 0] + R[r, 1] * a[i, 1] + R[r, 2] * a[i, 2]) - b[i, r]
        f[i] = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]) - lengths[i] * lengths[i]
        for r in range(3):
            J[i, r] = 2.0 * v[r]
        for j in range(3):
            acc = 0.0
            for r in range(3):
                acc += v[r] * (D[j, r, 0] * a[i, 0] + D[j, r, 1] * a[i, 1] + D[j, r, 2] * a[i, 2])
            J[i, 3 + j] = 2.0 * acc
    return f, J


@njit(cache=True)
def newton_euler_kernel(a, b, lengths, y0, f_tol, max_iter, x_max):
    """Newton-Raphson on the rotation-matrix model (Sec. 4.4): unknowns ``(P, alpha, beta, gamma)``."""
    n = y0.shape[0]
    hist, its = _alloc(max_iter, n)
    extra = np.zeros(2, dtype=np.int64)
    y = y0.copy()
    f, J = _euler_system(a, b, lengths, y)
    hist[0] = _max_abs(f)
    its[0] = y
    if not (_all_finite(f) and _all_finite(J)):
        return y, 0, hist, its, STATUS_NONFINITE, extra
    for k in range(max_iter):
        if hist[k] <= f_tol:
            return y, k, hist, its, STATUS_CONVERGED, extra
        dy, ok = _solve(J, f)
        if not ok:
            return y, k, hist, its, STATUS_SINGULAR, extra
        yn = y - dy
        if not _all_finite(yn):
            return y, k, hist, its, STATUS_NONFINITE, extra
        if _max_abs(yn) > x_max:
            return y, k, hist, its, STATUS_DIVERGED, extra
        fn, Jn = _euler_system(a, b, lengths, yn)
        if not (_all_finite(fn) and _all_finite(Jn)):
            return y, k, hist, its, STATUS_NONFINITE, extra
        y = yn
        f = fn
        J = Jn
        hist[k + 1] = _max_abs(f)
        its[k + 1] = y
    if hist[max_iter] <= f_tol:
        return y, max_iter, hist, its, STATUS_CONVERGED, extra
    return y, max_iter, hist, its, STATUS_MAX_ITER, extra
