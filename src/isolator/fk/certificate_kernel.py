r"""The Kantorovich certificate of ONE answer as a compiled kernel (numba): :func:`certify_one`.

The arithmetic of :func:`isolator.fk.certificate.certify` (Eqs. 27, 31, 32, 35; the bounds, the
rounding margins and the pose radii of that module's docstring, unchanged) for a single ``x``,
written as loops so one call costs microseconds instead of the ~300 us of NumPy's small-array
overhead; the lean API (``forward_kinematics(..., trace=False)``) certifies every answer with it.
Sums run in another order than NumPy's ``einsum`` and the inverse of ``J(x)`` is a Gauss-Jordan
elimination instead of LAPACK's: the computed ``h, eta, omega`` differ from :func:`certify`'s in the
last bits, and the bounds stay rigorous because every margin (``gamma_n`` times sums of absolute
values, ``||I - A J||`` for the inexact inverse) holds for any summation order and any approximate
inverse. ``tests/fk/test_certificate_kernel.py`` checks the two against each other.

References
----------
Zheng et al. (2023), Eqs. 27, 31, 32, 35.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from ..geometry import Geometry
from .certificate import _G9, _G80, _U, _UP, Certificate, _gamma, _row_scale, _scaled_q, certificate_message
from .compiled import _gauss_inverse

__all__ = ["certify_one", "certified_many"]

_G8, _G32 = _gamma(8), _gamma(32)
_SQRT2 = math.sqrt(2.0)


@njit(cache=True, error_model="numpy")
def _fro(v):  # type: ignore[no-untyped-def]
    s = 0.0
    for e in v.ravel():
        s += e * e
    return np.sqrt(s)


@njit(cache=True, error_model="numpy")
def kantorovich_one(Qs, Qmag, Cs, Cabs, x, ell, out):  # type: ignore[no-untyped-def]
    """``out[:] = (ok, good, normE, eta, omega, h, margin, r_minus, r_plus, mm, deg)`` of one answer ``x`` (8,).

    ``Qs, Qmag`` (8, 8, 8) and ``Cs, Cabs`` (8,) of the scaled frame (:mod:`isolator.fk.certificate`).
    """
    n = 8
    xs = x.copy()
    for j in range(4, 8):
        xs[j] = x[j] / ell
    ax = np.abs(xs)
    f = np.empty(n)
    df = np.empty(n)
    J = np.empty((n, n))
    dJ = np.empty((n, n))
    for i in range(n):  # j outer, k inner: contiguous in Q[i, j, :]
        for k in range(n):
            J[i, k] = 0.0
            dJ[i, k] = 0.0
        for j in range(n):
            xj = xs[j]
            aj = ax[j]
            for k in range(n):
                J[i, k] += xj * Qs[i, j, k]
                dJ[i, k] += aj * Qmag[i, j, k]
        fi = 0.0
        di = 0.0
        for k in range(n):
            fi += J[i, k] * xs[k]
            di += dJ[i, k] * ax[k]
            dJ[i, k] *= _G80
        f[i] = 0.5 * fi + Cs[i]
        df[i] = _G80 * (0.5 * di + abs(Cs[i])) + (_G9 + _G80) * Cabs[i]
    ok = True
    for v in J.ravel():
        if not np.isfinite(v):
            ok = False
    A = np.full((n, n), np.nan)
    if ok:
        ok = _gauss_inverse(J.copy(), A)
        for v in A.ravel():
            if not np.isfinite(v):
                ok = False
    aA = np.abs(A)
    normA = _fro(A)
    # E = I - A J, B = |A| |J| + I, g = A f, |A| |f| (loops: no BLAS call for 8 x 8)
    e2 = 0.0
    b2 = 0.0
    g2 = 0.0
    h2 = 0.0
    for m in range(n):
        gm = 0.0
        hm = 0.0
        for i in range(n):
            gm += A[m, i] * f[i]
            hm += aA[m, i] * abs(f[i])
        g2 += gm * gm
        h2 += hm * hm
        for k in range(n):
            s = 0.0
            t = 0.0
            for i in range(n):
                s += A[m, i] * J[i, k]
                t += aA[m, i] * abs(J[i, k])
            d = (1.0 if m == k else 0.0) - s
            e2 += d * d
            t += 1.0 if m == k else 0.0
            b2 += t * t
    normE = np.sqrt(e2) * _UP + _G80 * np.sqrt(b2) + normA * _fro(dJ)
    beta = _UP / (1.0 - normE)
    naive = np.sqrt(g2)
    Af = naive * _UP + _G80 * np.sqrt(h2) + normA * _fro(df)
    eta = beta * Af * _UP
    # W_m = sum_i A_mi Q_i; M = sum_m W_m^2; tr = sum W^2; dW = ||sum_i |A_mi| Qmag_i||_F
    W = np.zeros((n, n, n))
    D = np.empty((n, n))
    dw2 = 0.0
    for m in range(n):  # i outer, (j, k) inner: contiguous
        D[:, :] = 0.0
        for i in range(n):
            ami = A[m, i]
            bmi = aA[m, i]
            for j in range(n):
                for k in range(n):
                    W[m, j, k] += ami * Qs[i, j, k]
                    D[j, k] += bmi * Qmag[i, j, k]
        for j in range(n):
            for k in range(n):
                dw2 += D[j, k] * D[j, k]
    M = np.zeros((n, n))
    tr = 0.0
    for m in range(n):
        for j in range(n):
            for k in range(n):
                w = W[m, j, k]
                tr += w * w
                for l in range(n):
                    M[j, l] += w * W[m, k, l]
    lam = np.inf
    fin = ok
    for v in M.ravel():
        if not np.isfinite(v):
            fin = False
    if fin:
        lam = np.linalg.eigvalsh(M)[-1]
    dW = _G80 * np.sqrt(dw2)
    K = (np.sqrt(max(lam, 0.0) + (_G80 + 64 * _U) * tr * _UP) + dW) * _UP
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


def certify_one(geometry: Geometry, lengths: np.ndarray, x: np.ndarray) -> Certificate:
    """:func:`isolator.fk.certificate.certify` of one validated answer ``x`` (8,) for ``lengths`` (6,), mm, compiled.

    No argument checks (the caller validated ``lengths``; ``x`` is a float64 (8,) array).
    """
    ell = 2.0 ** round(math.log2(float(np.mean(lengths))))
    a, b = geometry.a, geometry.b
    Qs, Qmag = _scaled_q(np.ascontiguousarray(a, dtype=np.float64).tobytes(),
                         np.ascontiguousarray(b, dtype=np.float64).tobytes(), ell)  # fmt: skip
    s = _row_scale(ell)
    ab = np.sum(a * a, axis=1) + np.sum(b * b, axis=1)
    l2 = lengths * lengths
    C = np.zeros(8)
    C[:6] = ab - l2
    C[6] = -1.0
    Cabs = np.zeros(8)
    Cabs[:6] = ab + l2
    out = np.empty(11)
    kantorovich_one(Qs, Qmag, s * C, s * Cabs, np.ascontiguousarray(x, dtype=np.float64), ell, out)
    ok, good = bool(out[0]), bool(out[1])
    normE, eta, omega, h, margin, r_minus, r_plus, mm, deg = (float(v) for v in out[2:])
    cert = good and h <= 0.5
    return Certificate(
        certified=cert, h=h, eta=eta, lipschitz=omega, existence_radius=r_minus, uniqueness_radius=r_plus,
        unique_radius_mm=mm, unique_radius_deg=deg, scale_mm=float(ell), rounding_margin=margin,
        message=certificate_message(cert, ok, good, normE, h, eta, omega, ell, r_minus, r_plus, mm, deg),
    )  # fmt: skip


@njit(cache=True, error_model="numpy", parallel=True)
def _kantorovich_many(Qs, Qmag, Cs, Cabs, X, ell, out):  # type: ignore[no-untyped-def]
    for p in prange(X.shape[0]):
        kantorovich_one(Qs, Qmag, Cs[p], Cabs[p], X[p], ell, out[p])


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
    out = np.zeros((len(lengths), 11))
    for e in np.unique(ells):
        idx = np.flatnonzero(ells == e)
        Qs, Qmag = _scaled_q(a.tobytes(), b.tobytes(), float(e))
        s = _row_scale(float(e))
        o = np.zeros((len(idx), 11))
        _kantorovich_many(Qs, Qmag, C[idx] * s, Cabs[idx] * s, np.ascontiguousarray(X[idx]), float(e), o)
        out[idx] = o
    return (out[:, 1] == 1.0) & (out[:, 5] <= 0.5)
