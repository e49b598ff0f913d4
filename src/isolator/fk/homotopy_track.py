r"""The numba path tracker of :mod:`isolator.fk.homotopy` (complex128, projective, adaptive RK4 + Newton).

Both homotopies of the all-modes solver are tracked by one kernel. In homogeneous coordinates
``X = (x_1..x_8, x_0)`` (``x = X[:8] / x_0``) the eight equations of Eq. 32 in the scaled frame
(:func:`isolator.fk.homotopy.scaled_system`) are ``F_i(X) = X[:8]^T Q_i X[:8] / 2 + c_i x_0^2``; a
random complex chart ``v . X = 1`` is the ninth equation, so paths that go to infinity (``x_0 -> 0``)
stay bounded. The homotopy is

.. math:: H_i(X, t) = a(t)\,(X_i^2 - x_0^2) + b(t)\,\tfrac12 X^T Q_i X + x_0^2\,(p(t)\, c^0_i + q(t)\, c^1_i),

* total degree (``kind = 0``, Sommese & Wampler 2005, Sec. 8.4): ``a = (1 - t) gamma``, ``b = q = t``,
  ``p = 0``; start points ``X_i = +-1``, ``x_0 = 1``;
* parameter homotopy (``kind = 1``): ``a = 0``, ``b = 1``, ``p = 1 - tau``, ``q = tau`` with the
  gamma arc ``tau(t) = gamma t / (1 + (gamma - 1) t)`` (a complex path from the start parameters
  ``c^0`` to the target ``c^1``, so no real discriminant point is crossed before ``t = 1``).

Each step: an RK4 predictor on ``dX/dt = -H_X^{-1} H_t`` and up to three Newton corrections at the
new ``t``; a step is accepted when the first correction is small (``<= 1e-3 |X|``, a guard against
path jumping) and the corrections contract to ``1e-8 |X|``; otherwise ``h`` is halved. After an
accepted step ``h`` is scaled by ``0.9 (1e-5 |X| / d_1)^{1/5}`` (``d_1`` the first correction, the
predictor's error, ``O(h^5)`` for RK4), clipped to ``[0.5, 4]`` (growth from the second accepted step on). Linear algebra: a 9 x 9 complex LU with partial pivoting written out in loops
(no allocation per step). At ``t = 1`` the endpoint is polished by Newton and its 1-norm condition
number ``||H_X|| ||H_X^{-1}||`` is returned.

References
----------
Zheng et al. (2023), Eqs. 27, 31, 32, 35. Sommese & Wampler, *The Numerical Solution of Systems of
Polynomials Arising in Engineering and Science* (2005), Ch. 2, 7, 8, 10.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

__all__ = ["STATUS_OK", "STATUS_MIN_STEP", "STATUS_MAX_STEPS", "STATUS_NONFINITE", "track_paths", "newton_real"]

STATUS_OK = 0  # reached t = 1
STATUS_MIN_STEP = 1  # step size fell below h_min before t = 1 (singular endpoint or path trouble)
STATUS_MAX_STEPS = 2  # step limit reached
STATUS_NONFINITE = 3  # NaN/inf in the predictor or corrector

_N = 9


@njit(cache=True)
def _coefs(kind, t, gamma, out):  # type: ignore[no-untyped-def]
    """``(a, b, p, q, a', b', p', q')`` of the homotopy at ``t`` (module docstring)."""
    if kind == 0:
        out[0] = (1.0 - t) * gamma
        out[1] = t
        out[2] = 0.0
        out[3] = t
        out[4] = -gamma
        out[5] = 1.0
        out[6] = 0.0
        out[7] = 1.0
    else:
        den = 1.0 + (gamma - 1.0) * t
        tau = gamma * t / den
        dtau = gamma / (den * den)
        out[0] = 0.0
        out[1] = 1.0
        out[2] = 1.0 - tau
        out[3] = tau
        out[4] = 0.0
        out[5] = 0.0
        out[6] = -dtau
        out[7] = dtau


@njit(cache=True)
def _evaluate(Q, c0, c1, v, X, cf, H, J, Ht):  # type: ignore[no-untyped-def]
    """``H(X, t)``, ``H_X`` (9 x 9) and ``H_t`` for the coefficients ``cf`` of :func:`_coefs`."""
    a, b, p, q = cf[0], cf[1], cf[2], cf[3]
    da, db, dp, dq = cf[4], cf[5], cf[6], cf[7]
    x0 = X[8]
    x02 = x0 * x0
    for i in range(8):
        sr = 0.0
        si = 0.0
        for k in range(8):
            yr = 0.0
            yi = 0.0
            for j in range(8):  # Q real: real times complex as two real products
                qv = Q[i, k, j]
                yr += qv * X[j].real
                yi += qv * X[j].imag
            J[i, k] = b * complex(yr, yi)
            xk = X[k]
            sr += xk.real * yr - xk.imag * yi
            si += xk.real * yi + xk.imag * yr
        s = 0.5 * complex(sr, si)
        g = X[i] * X[i] - x02
        cc = p * c0[i] + q * c1[i]
        dcc = dp * c0[i] + dq * c1[i]
        H[i] = a * g + b * s + x02 * cc
        Ht[i] = da * g + db * s + x02 * dcc
        J[i, i] += 2.0 * a * X[i]
        J[i, 8] = -2.0 * a * x0 + 2.0 * x0 * cc
    acc = -1.0 + 0.0j
    for k in range(9):
        J[8, k] = v[k]
        acc += v[k] * X[k]
    H[8] = acc
    Ht[8] = 0.0


@njit(cache=True)
def _lu(A, piv):  # type: ignore[no-untyped-def]
    """In-place LU with partial pivoting of a 9 x 9 complex matrix; False if a pivot is exactly zero."""
    for k in range(_N):
        m = k
        best = abs(A[k, k])
        for i in range(k + 1, _N):
            r = abs(A[i, k])
            if r > best:
                best, m = r, i
        piv[k] = m
        if best == 0.0:
            return False
        if m != k:
            for j in range(_N):
                tmp = A[k, j]
                A[k, j] = A[m, j]
                A[m, j] = tmp
        inv = 1.0 / A[k, k]
        for i in range(k + 1, _N):
            f = A[i, k] * inv
            A[i, k] = f
            if f != 0.0:
                for j in range(k + 1, _N):
                    A[i, j] -= f * A[k, j]
    return True


@njit(cache=True)
def _lu_solve(A, piv, b):  # type: ignore[no-untyped-def]
    """Solve in place with the factors of :func:`_lu`."""
    for k in range(_N):
        m = piv[k]
        if m != k:
            tmp = b[k]
            b[k] = b[m]
            b[m] = tmp
    for i in range(1, _N):
        s = b[i]
        for j in range(i):
            s -= A[i, j] * b[j]
        b[i] = s
    for i in range(_N - 1, -1, -1):
        s = b[i]
        for j in range(i + 1, _N):
            s -= A[i, j] * b[j]
        b[i] = s / A[i, i]


@njit(cache=True)
def _norm(v):  # type: ignore[no-untyped-def]
    s = 0.0
    for i in range(v.shape[0]):
        s += v[i].real * v[i].real + v[i].imag * v[i].imag
    return np.sqrt(s)


@njit(cache=True)
def _velocity(Q, c0, c1, v, X, kind, t, gamma, cf, H, J, Ht, piv, out):  # type: ignore[no-untyped-def]
    """``dX/dt = -H_X^{-1} H_t`` into ``out``; False if ``H_X`` is exactly singular."""
    _coefs(kind, t, gamma, cf)
    _evaluate(Q, c0, c1, v, X, cf, H, J, Ht)
    if not _lu(J, piv):
        return False
    for i in range(_N):
        out[i] = -Ht[i]
    _lu_solve(J, piv, out)
    return True


@njit(cache=True)
def _newton(Q, c0, c1, v, X, kind, t, gamma, cf, H, J, Ht, piv):  # type: ignore[no-untyped-def]
    """One Newton correction of ``X`` at ``t`` in place; returns ``|dX|`` (inf if singular)."""
    _coefs(kind, t, gamma, cf)
    _evaluate(Q, c0, c1, v, X, cf, H, J, Ht)
    if not _lu(J, piv):
        return np.inf
    _lu_solve(J, piv, H)
    for i in range(_N):
        X[i] -= H[i]
    return _norm(H)


@njit(cache=True)
def _condition(Q, c0, c1, v, X, kind, gamma, cf, H, J, Ht, piv, e):  # type: ignore[no-untyped-def]
    """1-norm condition number of ``H_X`` at ``(X, t = 1)`` (inf if singular)."""
    _coefs(kind, 1.0, gamma, cf)
    _evaluate(Q, c0, c1, v, X, cf, H, J, Ht)
    nrm = 0.0
    for j in range(_N):
        s = 0.0
        for i in range(_N):
            s += abs(J[i, j])
        nrm = max(nrm, s)
    if not _lu(J, piv):
        return np.inf
    inrm = 0.0
    for j in range(_N):
        for i in range(_N):
            e[i] = 0.0
        e[j] = 1.0
        _lu_solve(J, piv, e)
        s = 0.0
        for i in range(_N):
            s += abs(e[i])
        inrm = max(inrm, s)
    return nrm * inrm


@njit(cache=True)
def _track_one(Q, c0, c1, v, X, kind, gamma, h0, h_min, max_steps):  # type: ignore[no-untyped-def]
    """Track one path from ``t = 0`` in place; returns ``(status, t_end, steps, rejected, cond)``."""
    cf = np.empty(8, dtype=np.complex128)
    H = np.empty(_N, dtype=np.complex128)
    Ht = np.empty(_N, dtype=np.complex128)
    J = np.empty((_N, _N), dtype=np.complex128)
    piv = np.empty(_N, dtype=np.int64)
    k1 = np.empty(_N, dtype=np.complex128)
    k2 = np.empty(_N, dtype=np.complex128)
    k3 = np.empty(_N, dtype=np.complex128)
    k4 = np.empty(_N, dtype=np.complex128)
    Y = np.empty(_N, dtype=np.complex128)
    t = 0.0
    h = h0
    steps = 0
    rejected = 0
    good = 0
    status = STATUS_OK
    while t < 1.0:
        if steps + rejected >= max_steps:
            status = STATUS_MAX_STEPS
            break
        if h < h_min:
            status = STATUS_MIN_STEP
            break
        if t + h > 1.0:
            h = 1.0 - t
        ok = _velocity(Q, c0, c1, v, X, kind, t, gamma, cf, H, J, Ht, piv, k1)
        if ok:
            for i in range(_N):
                Y[i] = X[i] + 0.5 * h * k1[i]
            ok = _velocity(Q, c0, c1, v, Y, kind, t + 0.5 * h, gamma, cf, H, J, Ht, piv, k2)
        if ok:
            for i in range(_N):
                Y[i] = X[i] + 0.5 * h * k2[i]
            ok = _velocity(Q, c0, c1, v, Y, kind, t + 0.5 * h, gamma, cf, H, J, Ht, piv, k3)
        if ok:
            for i in range(_N):
                Y[i] = X[i] + h * k3[i]
            ok = _velocity(Q, c0, c1, v, Y, kind, t + h, gamma, cf, H, J, Ht, piv, k4)
        accepted = False
        if ok:
            for i in range(_N):
                Y[i] = X[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
            scale = _norm(Y)
            if not np.isfinite(scale):
                status = STATUS_NONFINITE
                break
            prev = np.inf
            d0 = np.inf
            for it in range(3):
                d = _newton(Q, c0, c1, v, Y, kind, t + h, gamma, cf, H, J, Ht, piv)
                if not np.isfinite(d):
                    break
                if it == 0:
                    d0 = d
                    if d > 1e-3 * scale:
                        break
                if it > 0 and d > 0.5 * prev:
                    break
                if d <= 1e-8 * scale:
                    accepted = True
                    break
                prev = d
        if accepted:
            for i in range(_N):
                X[i] = Y[i]
            t = t + h
            if 1.0 - t < 1e-15:
                t = 1.0
            steps += 1
            good += 1
            # next step from the predictor error (the first correction, ~ h^5 for RK4): aim at 1e-5 |X|
            fac = 4.0 if d0 <= 0.0 else (1e-5 * scale / d0) ** 0.2
            fac = min(4.0, max(0.5, 0.9 * fac))
            if good >= 2 or fac < 1.0:
                h *= fac
        else:
            rejected += 1
            good = 0
            h *= 0.5
    cond = np.inf
    if status == STATUS_OK:
        for _ in range(3):
            d = _newton(Q, c0, c1, v, X, kind, 1.0, gamma, cf, H, J, Ht, piv)
            if not np.isfinite(d) or d <= 1e-15 * _norm(X):
                break
        e = np.empty(_N, dtype=np.complex128)
        cond = _condition(Q, c0, c1, v, X, kind, gamma, cf, H, J, Ht, piv, e)
    return status, t, steps, rejected, cond


@njit(cache=True, parallel=True)
def track_paths(Q, c0, c1, v, X0, kind, gamma, h0, h_min, max_steps, X, status, t_end, steps, rejected, cond):  # type: ignore[no-untyped-def]
    """Track every row of ``X0`` (shape (n, 9), on the chart ``v . X = 1``) in parallel (``prange``).

    ``Q`` (8, 8, 8) real, ``c0``, ``c1`` (8,) complex, ``v`` (9,) complex, ``kind`` 0 (total degree)
    or 1 (parameter homotopy, gamma arc). Outputs (length n): endpoints ``X``, ``status`` (codes of
    this module), ``t_end``, accepted ``steps``, ``rejected`` steps, ``cond`` (1-norm condition of
    ``H_X`` at the polished endpoint; inf unless ``status == STATUS_OK``).
    """
    for p in prange(X0.shape[0]):
        for i in range(_N):
            X[p, i] = X0[p, i]
        s, te, ns, nr, c = _track_one(Q, c0, c1, v, X[p], kind, gamma, h0, h_min, max_steps)
        status[p] = s
        t_end[p] = te
        steps[p] = ns
        rejected[p] = nr
        cond[p] = c


@njit(cache=True)
def newton_real(Q, c, x, iters):  # type: ignore[no-untyped-def]
    """Newton in real arithmetic on ``f(x) = x^T Q x / 2 + c`` (8 x 8, Eq. 32) in place; returns ``max|f|``.

    Stops after ``iters`` iterations or when the step stops decreasing the residual.
    """
    J = np.empty((8, 8))
    f = np.empty(8)
    xp = np.empty(8)
    best = np.inf
    for it in range(iters + 1):
        r = 0.0
        for i in range(8):
            s = 0.0
            for k in range(8):
                y = 0.0
                for j in range(8):
                    y += Q[i, k, j] * x[j]
                J[i, k] = y
                s += x[k] * y
            f[i] = 0.5 * s + c[i]
            r = max(r, abs(f[i]))
        if not (r < best):  # no decrease: back to the previous iterate
            for i in range(8):
                x[i] = xp[i]
            break
        best = r
        if it == iters or r == 0.0:
            break
        for i in range(8):
            xp[i] = x[i]
        # Gaussian elimination with partial pivoting, f overwritten by the step
        for k in range(8):
            m = k
            for i in range(k + 1, 8):
                if abs(J[i, k]) > abs(J[m, k]):
                    m = i
            if J[m, k] == 0.0:
                return best
            if m != k:
                for j in range(8):
                    J[k, j], J[m, j] = J[m, j], J[k, j]
                f[k], f[m] = f[m], f[k]
            for i in range(k + 1, 8):
                fac = J[i, k] / J[k, k]
                for j in range(k, 8):
                    J[i, j] -= fac * J[k, j]
                f[i] -= fac * f[k]
        for i in range(7, -1, -1):
            s = f[i]
            for j in range(i + 1, 8):
                s -= J[i, j] * f[j]
            f[i] = s / J[i, i]
        for i in range(8):
            x[i] -= f[i]
    return best
