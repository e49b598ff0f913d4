r"""The Kantorovich certificate of ONE answer as a compiled kernel (numba): :func:`certify_one`.

The arithmetic of :func:`isolator.fk.certificate.certify` (Eqs. 27, 31, 32, 35; the bounds, the
rounding margins and the pose radii of that module's docstring, unchanged) for a single ``x``,
written as loops so one call costs a few microseconds instead of the ~300 us of NumPy's small-array
overhead; the lean API (``forward_kinematics(..., trace=False)``) certifies every answer with it.
Sums run in another order than NumPy's ``einsum`` and the inverse of ``J(x)`` is a Gauss-Jordan
elimination instead of LAPACK's: the computed ``h, eta, omega`` differ from :func:`certify`'s by
rounding (``eta`` and ``h`` by up to ~0.5 % at a root, where ``f(x)`` is rounding noise; ``omega`` by
~1e-9), and the bounds stay rigorous because every margin (``gamma_n`` times sums of absolute values,
``||I - A J||`` for the inexact inverse) holds for any summation order and any approximate inverse.
``tests/fk/test_certificate_kernel.py`` checks the two against each other.

Where the cost goes: ``M = sum_m W_m W_m^T`` is formed as ``sum_{i <= k} (A^T A)_ik (Q_i Q_k + Q_k Q_i)``
from the cached products (about 1600 multiply-adds instead of the 8200 of the tensor ``W = A Q``), and
``lambda_max(M)`` is bounded by four squarings (:func:`isolator.fk.certificate.lambda_max_bound`), not by
an eigensolver.

References
----------
Zheng et al. (2023), Eqs. 27, 31, 32, 35.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from ..geometry import Geometry
from .certificate import (
    _G8,
    _G9,
    _G80,
    _TINY,
    _UP,
    _UPN,
    SQUARINGS,
    Certificate,
    _gamma,
    _row_scale,
    _scaled_q,
    certificate_message,
)
from .kernels import _gauss_inverse_flat

__all__ = ["certify_one", "certified_many", "kantorovich_one", "lambda_max_bound_one"]

_G32 = _gamma(32)
_SQRT2 = math.sqrt(2.0)


#: Rows of the (rows, 8) work array of :func:`kantorovich_one`
WORK_ROWS = 66


@njit(cache=True, error_model="numpy", inline="always")
def _square(X, Y):  # type: ignore[no-untyped-def]
    """``Y <- fl(X X)`` for an exactly symmetric 8 x 8 ``X`` (upper triangle, mirrored); returns ``||X||_F^2``."""
    s = 0.0
    for j in range(8):
        for k in range(8):
            s += X[j, k] * X[j, k]
        for l in range(j, 8):
            t = 0.0
            for k in range(8):
                t += X[j, k] * X[k, l]
            Y[j, l] = t
            Y[l, j] = t
    return s


@njit(cache=True, error_model="numpy")
def lambda_max_bound_one(M, X, Y, errs):  # type: ignore[no-untyped-def]
    """:func:`isolator.fk.certificate.lambda_max_bound` of one exactly symmetric, finite 8 x 8 ``M``; ``X, Y``
    (8, 8) and ``errs`` (>= SQUARINGS,) work space."""
    top = 0.0
    for j in range(8):
        for k in range(8):
            top = max(top, abs(M[j, k]))
    if top == 0.0:
        return 0.0
    e = math.frexp(top)[1]
    sc = math.ldexp(1.0, -e)
    for j in range(8):
        for k in range(8):
            X[j, k] = M[j, k] * sc
    for q in range(SQUARINGS):
        if q % 2 == 0:
            errs[q] = _G8 * _square(X, Y) * _UPN + _TINY
        else:
            errs[q] = _G8 * _square(Y, X) * _UPN + _TINY
    Z = X if SQUARINGS % 2 == 0 else Y
    s = 0.0
    for j in range(8):
        for k in range(8):
            s += Z[j, k] * Z[j, k]
    b = np.sqrt(s * _UPN) * _UP
    for q in range(SQUARINGS - 1, -1, -1):
        b = np.sqrt((b + errs[q]) * _UP) * _UP
    return math.ldexp(b, e)


@njit(cache=True, error_model="numpy")
def kantorovich_one(Qs, Qmag, qn, P, Cs, Cabs, x, ell, out, work):  # type: ignore[no-untyped-def]
    """``out[:] = (ok, good, normE, eta, omega, h, margin, r_minus, r_plus, mm, deg, max|f'_i / s_i|)`` of one
    answer ``x`` (8,); the last is ``max|f_i(x)|`` of Eq. 32 unscaled (mm^2 for the legs; the row scales ``s_i``
    are powers of two, so this is exact).

    ``Qs, Qmag`` (8, 8, 8), ``qn = ||Qmag_i||_F`` (8,), the products ``P`` (36, 36) and ``Cs, Cabs`` (8,) of the
    scaled frame (:func:`isolator.fk.certificate._scaled_q`); ``work`` (:data:`WORK_ROWS`, 8) scratch space.
    """
    n = 8
    J, A, T, G, M, X, Y = work[0:8], work[8:16], work[16:24], work[24:32], work[32:40], work[40:48], work[48:56]
    xs, ax, f, df = work[56], work[57], work[58], work[59]
    u = work[60:65].reshape(40)  # the 36 upper-triangle entries of M
    for j in range(n):
        xs[j] = x[j] / ell if j >= 4 else x[j]
        ax[j] = abs(xs[j])
    dj2 = 0.0
    fmax = 0.0
    ok = True
    for i in range(n):
        fi = 0.0
        di = 0.0
        for k in range(n):  # J_ik = sum_j x_j Q_ijk; gamma_80 t bounds its rounding, t = sum_j |x_j| Qmag_ijk
            s = 0.0
            t = 0.0
            for j in range(n):
                s += xs[j] * Qs[i, j, k]
                t += ax[j] * Qmag[i, j, k]
            J[i, k] = s
            ok = ok and np.isfinite(s)
            fi += s * xs[k]
            di += t * ax[k]
            dj2 += t * t
        f[i] = 0.5 * fi + Cs[i]
        df[i] = _G80 * (0.5 * di + abs(Cs[i])) + (_G9 + _G80) * Cabs[i]
        # f' = s f with s = ell^-2, 1, 1 / ell (exact): max|f| of Eq. 32 in mm^2
        fu = abs(f[i]) * (ell * ell if i < 6 else (ell if i == 7 else 1.0))
        if not (fu <= fmax):
            fmax = fu
    if ok:  # A <- J^-1: the driver's Gauss-Jordan inverse on the flat view (T, rows 16-23, is destroyed)
        for i in range(n):
            for k in range(n):
                T[i, k] = J[i, k]
        ok = _gauss_inverse_flat(work.reshape(work.size), 128, 64)
    if ok:
        for i in range(n):
            for k in range(n):
                ok = ok and np.isfinite(A[i, k])
    if not ok:
        A[:, :] = np.nan
    # ||A||, E = I - A J, g = A f, |A| |f| (loops: no BLAS call for 8 x 8); || |A| |J| + I ||_F <= ||A|| ||J|| + 3
    a2 = 0.0
    e2 = 0.0
    j2 = 0.0
    g2 = 0.0
    h2 = 0.0
    df2 = 0.0
    for m in range(n):
        gm = 0.0
        hm = 0.0
        for i in range(n):
            gm += A[m, i] * f[i]
            hm += abs(A[m, i]) * abs(f[i])
            a2 += A[m, i] * A[m, i]
        g2 += gm * gm
        h2 += hm * hm
        df2 += df[m] * df[m]
        for k in range(n):
            s = 0.0
            for i in range(n):
                s += A[m, i] * J[i, k]
            d = (1.0 if m == k else 0.0) - s
            e2 += d * d
            j2 += J[m, k] * J[m, k]
    normA = np.sqrt(a2)
    normE = np.sqrt(e2) * _UP + _G80 * (normA * np.sqrt(j2) + 3.0) * _UP + normA * _G80 * np.sqrt(dj2)
    beta = _UP / (1.0 - normE)
    naive = np.sqrt(g2)
    Af = naive * _UP + _G80 * np.sqrt(h2) + normA * np.sqrt(df2)
    eta = beta * Af * _UP
    # M = sum_m W_m W_m^T = sum_{i <= k} (A^T A)_ik P_(i,k) (upper triangles); ||M~ - M||_2 <= gamma_80 |||A| q||^2
    dw2 = 0.0
    for i in range(n):
        for k in range(n):
            G[i, k] = 0.0
    for m in range(n):
        dwm = 0.0
        for i in range(n):
            ami = A[m, i]
            dwm += abs(ami) * qn[i]
            for k in range(i, n):
                G[i, k] += ami * A[m, k]
        dw2 += dwm * dwm
    for e in range(36):
        u[e] = 0.0
    p = 0
    for i in range(n):
        for k in range(i, n):
            g = G[i, k]
            for e in range(36):
                u[e] += g * P[p, e]
            p += 1
    e = 0
    fin = ok
    for j in range(n):
        for l in range(j, n):
            M[j, l] = u[e]
            M[l, j] = u[e]
            fin = fin and np.isfinite(u[e])
            e += 1
    lam = lambda_max_bound_one(M, X, Y, work[65]) if fin else np.inf
    K = np.sqrt((lam + _G80 * dw2 * _UPN) * _UP) * _UP
    omega = beta * K * _UP
    h = omega * eta * _UP
    good = ok and normE < 0.5 and np.isfinite(h)
    if not good:
        h = np.inf
    cert = good and h <= 0.5
    r_minus, r_plus, mm, deg = np.nan, 0.0, 0.0, 0.0
    if cert:
        sq = np.sqrt(max(1.0 - 2.0 * h, 0.0))
        r_minus = 2.0 * eta / (1.0 + sq) * (1.0 + _G8)
        r_plus = (1.0 + sq) / omega * (1.0 - _G8)
        # pose radii (isolator.fk.certificate._pose_radii)
        n2 = x[0] * x[0] + x[1] * x[1] + x[2] * x[2] + x[3] * x[3]
        nq = np.sqrt(n2)
        sdot = x[0] * x[4] + x[1] * x[5] + x[2] * x[6] + x[3] * x[7]
        qd2 = x[4] * x[4] + x[5] * x[5] + x[6] * x[6] + x[7] * x[7]
        d2 = 0.0
        xs2 = 0.0
        for j in range(4):
            e = x[j] / nq - xs[j]
            d2 += e * e
            e = (x[4 + j] / nq - sdot * x[j] / (n2 * nq)) / ell - xs[4 + j]
            d2 += e * e
        for j in range(8):
            xs2 += xs[j] * xs[j]
        normP = 2.0 * np.sqrt(max(qd2 * n2 - sdot * sdot, 0.0)) / n2
        d0 = np.sqrt(d2) * _UP + _G32 * np.sqrt(xs2)
        r = max(r_plus * (1.0 - _G8) - d0, 0.0)
        sr = r / _SQRT2
        if sr >= _SQRT2:
            deg = 180.0
        else:
            deg = math.degrees(4.0 * math.asin(min(sr / 2.0, 1.0)))
        deg = min(deg * (1.0 - _G8), 180.0)
        mm = (2.0 * ell * sr - normP * min(sr, _SQRT2)) * (1.0 - _G8)
        mm = max(mm, 0.0) if np.isfinite(mm) else 0.0
        deg = deg if np.isfinite(deg) else 0.0
    out[0] = 1.0 if ok else 0.0
    out[1] = 1.0 if good else 0.0
    out[2] = normE
    out[3] = eta if good else np.inf
    out[4] = omega if good else np.inf
    out[5] = h
    out[6] = eta - beta * naive if good else np.inf
    out[7] = r_minus
    out[8] = r_plus
    out[9] = mm
    out[10] = deg
    out[11] = fmax


def certify_one(geometry: Geometry, lengths: np.ndarray, x: np.ndarray) -> Certificate:
    """:func:`isolator.fk.certificate.certify` of one validated answer ``x`` (8,) for ``lengths`` (6,), mm, compiled.

    No argument checks (the caller validated ``lengths``; ``x`` is a float64 (8,) array).
    """
    ell = 2.0 ** round(math.log2(float(np.mean(lengths))))
    a, b = geometry.a, geometry.b
    Qs, Qmag, qn, P = _scaled_q(np.ascontiguousarray(a, dtype=np.float64).tobytes(),
                                np.ascontiguousarray(b, dtype=np.float64).tobytes(), ell)  # fmt: skip
    s = _row_scale(ell)
    ab = np.sum(a * a, axis=1) + np.sum(b * b, axis=1)
    l2 = lengths * lengths
    C = np.zeros(8)
    C[:6] = ab - l2
    C[6] = -1.0
    Cabs = np.zeros(8)
    Cabs[:6] = ab + l2
    out = np.empty(12)
    x = np.ascontiguousarray(x, dtype=np.float64)
    kantorovich_one(Qs, Qmag, qn, P, s * C, s * Cabs, x, ell, out, np.empty((WORK_ROWS, 8)))
    ok, good = bool(out[0]), bool(out[1])
    normE, eta, omega, h, margin, r_minus, r_plus, mm, deg = (float(v) for v in out[2:11])
    cert = good and h <= 0.5
    return Certificate(
        certified=cert, h=h, eta=eta, lipschitz=omega, existence_radius=r_minus, uniqueness_radius=r_plus,
        unique_radius_mm=mm, unique_radius_deg=deg, scale_mm=float(ell), rounding_margin=margin,
        message=certificate_message(cert, ok, good, normE, h, eta, omega, ell, r_minus, r_plus, mm, deg),
    )  # fmt: skip


@njit(cache=True, error_model="numpy", parallel=True)
def _kantorovich_many(Qs, Qmag, qn, P, Cs, Cabs, X, ell, out):  # type: ignore[no-untyped-def]
    for p in prange(X.shape[0]):
        kantorovich_one(Qs, Qmag, qn, P, Cs[p], Cabs[p], X[p], ell, out[p], np.empty((WORK_ROWS, 8)))


def certified_many(geometry: Geometry, lengths: np.ndarray, X: np.ndarray) -> np.ndarray:
    """``certify(geometry, lengths, X).certified`` of validated ``lengths (N, 6)``, answers ``X (N, 8)``, compiled
    and in parallel over the answers (the verdicts of :func:`certify_one`)."""
    from .certificate import scale_length

    ells = scale_length(lengths)
    a = np.ascontiguousarray(geometry.a, dtype=np.float64)
    b = np.ascontiguousarray(geometry.b, dtype=np.float64)
    ab = np.sum(a * a, axis=1) + np.sum(b * b, axis=1)
    l2 = lengths * lengths
    C = np.zeros((len(lengths), 8))
    Cabs = np.zeros((len(lengths), 8))
    C[:, :6], C[:, 6], Cabs[:, :6] = ab - l2, -1.0, ab + l2
    out = np.zeros((len(lengths), 12))
    for e in np.unique(ells):
        idx = np.flatnonzero(ells == e)
        Qs, Qmag, qn, P = _scaled_q(a.tobytes(), b.tobytes(), float(e))
        s = _row_scale(float(e))
        o = np.zeros((len(idx), 12))
        _kantorovich_many(Qs, Qmag, qn, P, C[idx] * s, Cabs[idx] * s, np.ascontiguousarray(X[idx]), float(e), o)
        out[idx] = o
    return (out[:, 1] == 1.0) & (out[:, 5] <= 0.5)
