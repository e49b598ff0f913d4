r"""Kantorovich certificates of forward-kinematics answers: existence and uniqueness radii (Eqs. 27, 31, 32, 35).

The FK system ``f(x) = x^T Q x / 2 + C`` (Eq. 32) is quadratic, so its Jacobian ``J(x)`` (rows
``x^T Q_i``, Eq. 35) is affine in ``x``: ``J(x) - J(y) = T(x - y)`` with ``T(v)`` the matrix of rows
``v^T Q_i``. The affine-invariant Newton-Kantorovich theorem (Deuflhard, *Newton Methods for
Nonlinear Problems*, 2004, Thm. 2.1; Ortega-Rheinboldt 12.6.2) at an answer ``x~`` reads: with

.. math::
    \eta \ge \|J(\tilde x)^{-1} f(\tilde x)\|, \qquad
    \omega \ge \sup_{|v| = 1} \|J(\tilde x)^{-1} T(v)\|, \qquad h = \omega \eta \le \tfrac12,

a root ``x*`` exists in the closed ball of radius ``r_- = (1 - \sqrt{1 - 2h}) / \omega`` about
``x~`` and it is the only root in the open ball of radius ``r_+ = (1 + \sqrt{1 - 2h}) / \omega``
(the Lipschitz condition holds on all of R^8 because ``f`` is quadratic). Norms are Euclidean.

The frame
---------
Everything is computed in a **scaled frame**: lengths are divided by ``scale_mm`` = the power of
two nearest the mean leg length (128 mm for the paper's isolator), so ``x' = (q_r, q_d / scale)``
has components of comparable size (``|q_d| ~ |P| / 2`` scales with lengths). A power of two makes
the scaling exact in floating point. Leg equations are divided by ``scale^2`` and ``f_8`` by
``scale`` (this does not change ``eta``, ``omega`` or ``h``: they are affine invariant in the range).

The bounds, rigorously
----------------------
``A`` is the floating-point inverse of ``J(x~)``, not the exact one. With ``E = I - A J(x~)`` and
``||E|| < 1``, ``beta = 1 / (1 - ||E||) >= ||(A J)^{-1}||`` and ``J^{-1} = (A J)^{-1} A``, so

* ``eta = beta (||A f(x~)|| + margins)``;
* ``omega = beta K`` with ``K >= sup ||A T(v)||``: row ``m`` of ``A T(v)`` is ``v^T W_m``,
  ``W_m = sum_i A_mi Q_i`` (the tensor ``A Q``), so ``||A T(v)||_F^2 = v^T M v`` with
  ``M = sum_m W_m W_m^T = sum_{i,k} (A^T A)_ik Q_i Q_k``, and ``K = sqrt(lambda_max(M))`` bounds it.
  ``M`` is formed from ``A^T A`` and the cached products ``Q_i Q_k + Q_k Q_i`` (no tensor ``W``), and
  ``lambda_max(M)`` is bounded from above without an eigensolver (:func:`lambda_max_bound`):
  ``lambda_max(M) <= ||M^16||_F^(1/16) = tr(M^32)^(1/32)`` by four squarings of ``M``, at most
  ``8^(1/32) = 1.067`` times ``lambda_max`` (1.0005 times in the median over the timing poses).

Rounding margins (``u`` the unit roundoff, ``gamma_n = n u / (1 - n u)``, elementwise bounds as in
Higham, *Accuracy and Stability of Numerical Algorithms*, 2002, Sec. 3.1): the float ``Q`` of
:func:`isolator.model.quadratic.quadratic_system` differs from the exact ``Q`` of the geometry's joints
by at most ``gamma_4 Qabs`` (``Qabs``: ``4 |a|_1 |b|_inf`` in the ``q_r q_r`` block, ``4 (|a|_inf +
|b|_inf)`` in the mixed blocks, 0 elsewhere) and ``C`` by ``gamma_9 (|a|^2 + |b|^2 + l^2)``; every
evaluation of ``f``, ``J``, ``A f`` and ``A J`` is then bounded by ``gamma_80`` times the same sums of
absolute values (at most 67 flops per entry; ``|| |A| |J| ||_F <= ||A||_F ||J||_F``). ``M`` (``A^T A``: 8 products, ``Q_i Q_k``: 16 products
and ``gamma_4`` of ``Q``, the sum over 36 pairs ``i <= k``) errs elementwise by at most ``gamma_80 sum_ik
(|A|^T |A|)_ik Qmag_i Qmag_k`` (``Qmag = |Q| + Qabs``), whose 2-norm is at most ``gamma_80 ||(|A|
q)||^2``, ``q_i = ||Qmag_i||_F``. The computed ``M`` is exactly symmetric (its upper triangle
mirrored); each squaring ``X -> fl(X X)`` errs by at most ``gamma_8 ||X||_F^2`` in the 2-norm, so
``rho(X)^2 <= rho(fl(X X)) + gamma_8 ||X||_F^2`` (Weyl) chains the squarings rigorously down to
``rho(X_4) <= ||X_4||_F``. ``rounding_margin`` is what these add to ``eta``. The tests check
certificates against exact rational arithmetic (:mod:`fractions`).

Pose radii
----------
Any other root ``y = (q, P q / 2)`` (unit ``q``, the sign nearest the answer's) lies outside the
uniqueness ball, hence at least ``r = r_+ - d_0`` from ``x^ = (q^, P~ q^ / 2)``, the normalised
re-encoding of the reported pose ``(P~, R~)`` (``d_0 = |x^ - x~|``, tiny). For unit quaternions at
rotation angle ``theta``, ``|q - q^| = 2 sin(theta / 4)``, and ``|q_d - q^_d| <= (|dP| + |P~| |q -
q^|) / 2``. Splitting ``r`` equally (``r / sqrt 2`` to each part):

* ``unique_radius_deg = 4 asin(r / (2 sqrt 2))`` (180 if the whole rotation group is covered);
* ``unique_radius_mm = r / sqrt 2 (2 scale - |P~|)`` (``0`` if negative),

so every **other** pose with these leg lengths is at least ``unique_radius_mm`` away in position
**or** at least ``unique_radius_deg`` in rotation from the reported pose. Conventions are in
``docs/equations.md``.

References
----------
Zheng et al. (2023), Eqs. 27, 31, 32, 35.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..checks import check_array
from ..geometry import Geometry, check_geometry
from ..model.quadratic import _cached_q

FloatArray = NDArray[np.float64]

__all__ = ["Certificate", "certify", "certificate_message", "lambda_max_bound", "scale_length"]

_U = np.finfo(float).eps / 2.0


def _gamma(n: int) -> float:
    return n * _U / (1.0 - n * _U)


_G80, _G4, _G8, _G9 = _gamma(80), _gamma(4), _gamma(8), _gamma(9)
_UP = 1.0 + _gamma(16)  # relative rounding of a computed norm / square root / division, upward
_UPN = 1.0 + _gamma(80)  # relative rounding of a sum of <= 80 non-negative terms, upward
#: Squarings of M in :func:`lambda_max_bound`: the bound is at most 8^(1 / 2^(p+1)) lambda_max (p = 4: 1.067)
SQUARINGS = 4
#: Absolute bound of the underflow of one 8 x 8 product (8 products per entry, 64 entries, 2^-1074 each)
_TINY = 1e-300


@dataclass(frozen=True, eq=False)
class Certificate:
    """A Kantorovich certificate of one answer ``x`` (or a batch: then every field is an array).

    Attributes
    ----------
    certified : bool
        ``h <= 1/2`` with every bound finite: a root exists within ``existence_radius`` of ``x`` and no
        other root lies within ``uniqueness_radius`` (scaled frame).
    h : float
        ``omega * eta`` (``inf`` if ``J(x)`` is singular or its computed inverse too inaccurate).
    eta : float
        Upper bound of ``||J(x)^{-1} f(x)||`` (the Newton step), scaled frame, rounding included.
    lipschitz : float
        ``omega``, upper bound of the Lipschitz constant of ``J(x)^{-1} J(.)``, scaled frame.
    existence_radius : float
        ``r_-``; NaN when not certified.
    uniqueness_radius : float
        ``r_+``; 0 when not certified (no uniqueness is established).
    unique_radius_mm, unique_radius_deg : float
        Every other root's pose differs from the reported pose by at least this much in position
        (mm) or in rotation angle (degrees); 0 when not certified.
    scale_mm : float
        The frame's length unit (a power of two near the mean leg length), mm.
    rounding_margin : float
        The amount added to ``eta`` for floating-point rounding (scaled frame).
    message : str
    """

    certified: Any
    h: Any
    eta: Any
    lipschitz: Any
    existence_radius: Any
    uniqueness_radius: Any
    unique_radius_mm: Any
    unique_radius_deg: Any
    scale_mm: Any
    rounding_margin: Any
    message: Any


def scale_length(lengths: ArrayLike) -> FloatArray:
    """The scaled frame's length unit: the power of two nearest the mean leg length (mm), batched over ``(...,)``."""
    lengths = np.asarray(lengths, dtype=float)
    return np.exp2(np.round(np.log2(np.mean(lengths, axis=-1))))


def _fro(a: FloatArray, axes: tuple[int, ...]) -> FloatArray:
    return np.sqrt(np.sum(a * a, axis=axes))


#: Index pairs (i, k), i <= k, of an 8 x 8 symmetric matrix's upper triangle, row by row (36)
_IU, _KU = np.triu_indices(8)


@lru_cache(maxsize=64)
def _scaled_q(a_bytes: bytes, b_bytes: bytes, ell: float) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """Scaled ``Q'`` (8, 8, 8), ``Qmag = |Q'| + Qabs'`` (the magnitudes every rounding bound is relative to),
    ``||Qmag_i||_F`` (8,) and the products ``P[(i, k), (j, l)] = (Q'_i Q'_k + Q'_k Q'_i)_jl`` (``Q'_i^2`` for
    ``i = k``) over the upper triangles (36, 36) of :func:`_gram`, cached."""
    a = np.frombuffer(a_bytes, dtype=np.float64).reshape(6, 3)
    b = np.frombuffer(b_bytes, dtype=np.float64).reshape(6, 3)
    Q = _cached_q(a_bytes, b_bytes)
    Qabs = np.zeros((8, 8, 8))
    a1, ainf, binf = np.sum(np.abs(a), axis=1), np.max(np.abs(a), axis=1), np.max(np.abs(b), axis=1)
    Qabs[:6, :4, :4] = (4.0 * a1 * binf)[:, None, None]
    Qabs[:6, :4, 4:] = Qabs[:6, 4:, :4] = (4.0 * (ainf + binf))[:, None, None]
    # x = D^-1 x', D^-1 = diag(1, 1, 1, 1, ell, ell, ell, ell); rows scaled by s (exact: ell is a power of 2)
    dinv = np.ones(8)
    dinv[4:] = ell
    s = _row_scale(ell)
    Qs = s[:, None, None] * Q * dinv[None, :, None] * dinv[None, None, :]
    Qmag = np.abs(Qs) + s[:, None, None] * Qabs * dinv[None, :, None] * dinv[None, None, :]
    qn = _fro(Qmag, (1, 2)) * _UPN
    QQ = np.einsum("ijk,mkl->imjl", Qs, Qs)
    P = (QQ + np.swapaxes(QQ, 0, 1))[_IU, _KU][:, _IU, _KU]
    P[_IU == _KU] /= 2.0  # Q_i^2 once (exact: a power of two)
    for v in (Qs, Qmag, qn, P):
        v.setflags(write=False)
    return Qs, Qmag, qn, P


def _row_scale(ell: float) -> FloatArray:
    s = np.ones(8)
    s[:6] = ell**-2.0
    s[7] = 1.0 / ell
    return s


def _scaled_system(
    geometry: Geometry, lengths: FloatArray, ell: float
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:
    """:func:`_scaled_q`'s ``Q', Qmag, ||Qmag_i||_F, P``, ``C'`` (B, 8), ``|a|^2 + |b|^2 + l^2`` scaled (B, 8)."""
    a = np.ascontiguousarray(geometry.a, dtype=np.float64)
    b = np.ascontiguousarray(geometry.b, dtype=np.float64)
    Qs, Qmag, qn, P = _scaled_q(a.tobytes(), b.tobytes(), float(ell))
    s = _row_scale(ell)
    C = np.zeros((len(lengths), 8))
    ab = np.sum(a * a, axis=1) + np.sum(b * b, axis=1)
    C[:, :6] = ab - lengths**2  # as isolator.model.quadratic.quadratic_system
    C[:, 6] = -1.0
    Cabs = np.zeros((len(lengths), 8))
    Cabs[:, :6] = ab + lengths**2
    return Qs, Qmag, qn, P, s * C, s * Cabs


def _inverse(J: FloatArray) -> tuple[FloatArray, NDArray[np.bool_]]:
    """Batched inverse; singular items get NaN and ``ok = False``."""
    ok = np.all(np.isfinite(J), axis=(-2, -1))
    A = np.full_like(J, np.nan)
    try:
        A[ok] = np.linalg.inv(J[ok])
    except np.linalg.LinAlgError:
        for k in np.flatnonzero(ok):
            try:
                A[k] = np.linalg.inv(J[k])
            except np.linalg.LinAlgError:
                ok[k] = False
    ok &= np.all(np.isfinite(A), axis=(-2, -1))
    return A, ok


def _kantorovich(geometry: Geometry, lengths: FloatArray, x: FloatArray, ell: float) -> dict[str, FloatArray]:
    """The certificate quantities of a batch ``lengths (B, 6)``, ``x (B, 8)`` sharing the frame unit ``ell``."""
    Qs, Qmag, qn, P, Cs, Cabs = _scaled_system(geometry, lengths, ell)
    xs = x.copy()
    xs[:, 4:] /= ell
    ax = np.abs(xs)
    with np.errstate(all="ignore"):
        f = 0.5 * np.einsum("bj,ijk,bk->bi", xs, Qs, xs) + Cs
        df = _G80 * (0.5 * np.einsum("bj,ijk,bk->bi", ax, Qmag, ax) + np.abs(Cs)) + (_G9 + _G80) * Cabs
        J = np.einsum("bj,ijk->bik", xs, Qs)
        dJ = _G80 * np.einsum("bj,ijk->bik", ax, Qmag)
        A, ok = _inverse(J)
        aA = np.abs(A)
        normA = _fro(A, (-2, -1))
        # E = I - A J_exact
        AJ = A @ J
        E = np.eye(8) - AJ
        normB = (normA * _fro(J, (-2, -1)) + 3.0) * _UP  # >= || |A| |J| + I ||_F (sub-multiplicative)
        normE = _fro(E, (-2, -1)) * _UP + _G80 * normB + normA * _fro(dJ, (-2, -1))
        beta = _UP / (1.0 - normE)
        # || A f_exact ||
        g = np.einsum("bmi,bi->bm", A, f)
        naive = np.linalg.norm(g, axis=-1)
        Af = (
            naive * _UP
            + _G80 * np.linalg.norm(np.einsum("bmi,bi->bm", aA, np.abs(f)), axis=-1)
            + normA * np.linalg.norm(df, axis=-1)
        )
        eta = beta * Af * _UP
        # K >= sup ||A T(v)||: K^2 >= lambda_max(M), M = sum_m W_m W_m^T, W_m = sum_i A_mi Q_i
        # (A^T A) by einsum and the sum over the 36 pairs by one matrix product per answer: a batch gives every
        # answer the bits of its single call
        G = np.einsum("bmi,bmk->bik", A, A)[:, None, _IU, _KU]
        M = _gram(np.matmul(G, P)[:, 0])
        lam = np.full(len(x), np.inf)
        fin = ok & np.all(np.isfinite(M), axis=(-2, -1))
        if np.any(fin):
            lam[fin] = lambda_max_bound(M[fin])
        dM = _G80 * np.sum((aA @ qn) ** 2, axis=-1) * _UPN  # >= ||M~ - M||_2
        K = np.sqrt((lam + dM) * _UP) * _UP
        omega = beta * K * _UP
        h = omega * eta * _UP
    good = ok & (normE < 0.5) & np.isfinite(h)
    h = np.where(good, h, np.inf)
    return {
        "f": f, "ok": ok, "good": good, "normE": normE, "eta": np.where(good, eta, np.inf),
        "omega": np.where(good, omega, np.inf), "h": h, "margin": np.where(good, eta - beta * naive, np.inf),
        "xs": xs,
    }  # fmt: skip


def _gram(upper: FloatArray) -> FloatArray:
    """The exactly symmetric (..., 8, 8) matrices of upper triangles (..., 36) (:data:`_IU`, :data:`_KU`)."""
    M = np.empty(upper.shape[:-1] + (8, 8))
    M[..., _IU, _KU] = upper
    M[..., _KU, _IU] = upper
    return M


_LOWER = np.tril(np.ones((8, 8), dtype=bool), -1)


def _mirror(X: FloatArray) -> FloatArray:
    """The upper triangle of each ``X`` (..., 8, 8) mirrored: exactly symmetric."""
    return np.where(_LOWER, np.swapaxes(X, -1, -2), X)


def lambda_max_bound(M: FloatArray) -> FloatArray:
    r"""A rigorous upper bound of the spectral radius of each exactly symmetric, finite ``M`` (..., 8, 8).

    With ``X_0 = 2^-e M`` (largest ``|entry|`` in ``[1/2, 1)``: exact, no overflow, ``rho(X_0) >= 1/2``) and
    ``X_{k+1} = fl(X_k X_k)`` (mirrored), ``rho(X_k)^2 = rho(X_k^2) <= rho(X_{k+1}) + gamma_8 ||X_k||_F^2``
    (Weyl; ``|fl(X X) - X X| <= gamma_8 |X| |X|`` elementwise and ``|| |X| |X| ||_2 <= ||X||_F^2``) and
    ``rho(X_p) <= ||X_p||_F``, so

    .. math:: \rho(M) \le 2^e\, b_0, \quad b_p = \|X_p\|_F, \quad b_k = \sqrt{b_{k+1} + \gamma_8 \|X_k\|_F^2},

    every step rounded upward; ``p = SQUARINGS``. Exact arithmetic would give
    ``||M^(2^p)||_F^(2^-p) = tr(M^(2^(p+1)))^(2^-(p+1))``, between ``rho(M)`` and ``8^(2^-(p+1)) rho(M)``
    (the lower end when one eigenvalue dominates). No eigensolver: the certificate's Lipschitz bound (Eq. 35).
    """
    M = np.asarray(M, dtype=float)
    top = np.max(np.abs(M), axis=(-2, -1))
    _, e = np.frexp(top)
    X = M * np.ldexp(1.0, -e)[..., None, None]
    errs = []
    for _ in range(SQUARINGS):
        errs.append(_G8 * np.sum(X * X, axis=(-2, -1)) * _UPN + _TINY)
        X = _mirror(X @ X)
    b = np.sqrt(np.sum(X * X, axis=(-2, -1)) * _UPN) * _UP
    for err in reversed(errs):
        b = np.sqrt((b + err) * _UP) * _UP
    return np.where(top > 0.0, np.ldexp(b, e), 0.0)


def _pose_radii(x: FloatArray, xs: FloatArray, ell: FloatArray, r_plus: FloatArray) -> tuple[FloatArray, FloatArray]:
    """``unique_radius_mm``, ``unique_radius_deg`` from the uniqueness radius (scaled) about the reported pose."""
    qr, qd = x[:, :4], x[:, 4:]
    with np.errstate(all="ignore"):
        # P = Im(2 q_d q_r*) / n^2 (Eq. 21) and x^ = (q^, P q^ / 2) in closed form: with s = q_r . q_d,
        # P q^ / 2 = q_d / n - s q_r / n^3 and |P| = 2 sqrt(|q_d|^2 n^2 - s^2) / n^2 (no quaternion products)
        n2 = np.sum(qr * qr, axis=-1, keepdims=True)
        n = np.sqrt(n2)
        sdot = np.sum(qr * qd, axis=-1, keepdims=True)
        xh = np.concatenate([qr / n, (qd / n - sdot * qr / (n2 * n)) / ell[:, None]], axis=-1)
        normP = 2.0 * np.sqrt(np.maximum(np.sum(qd * qd, axis=-1) * n2[:, 0] - sdot[:, 0] ** 2, 0.0)) / n2[:, 0]
        d0 = np.linalg.norm(xh - xs, axis=-1) * _UP + _gamma(32) * np.linalg.norm(xs, axis=-1)
        r = np.maximum(r_plus * (1.0 - _gamma(8)) - d0, 0.0)
        sr = r / math.sqrt(2.0)
        deg = np.where(sr >= math.sqrt(2.0), 180.0, np.degrees(4.0 * np.arcsin(np.minimum(sr / 2.0, 1.0))))
        deg = np.minimum(deg * (1.0 - _gamma(8)), 180.0)
        mm = (2.0 * ell * sr - normP * np.minimum(sr, math.sqrt(2.0))) * (1.0 - _gamma(8))
    return np.where(np.isfinite(mm), np.maximum(mm, 0.0), 0.0), np.where(np.isfinite(deg), deg, 0.0)


def certificate_message(certified: bool, ok: bool, good: bool, normE: float, h: float, eta: float, omega: float,
                        ell: float, r_minus: float, r_plus: float, mm: float, deg: float) -> str:  # fmt: skip
    """The message of :func:`certify` for one answer (also the compiled ``certify_one``'s)."""
    if certified:
        return (
            f"certified: Kantorovich h = {h:.3g} <= 1/2 (scaled frame, lengths / {ell:g} mm): a root "
            f"within {r_minus:.3g} of x and no other within {r_plus:.3g}; every other pose with these "
            f"lengths is >= {mm:.3g} mm or >= {deg:.3g} deg from this one"
        )
    if not ok:
        return "not certified: J(x) is singular (no inverse), no Kantorovich bound"
    if not good:
        return f"not certified: the computed inverse of J(x) is too inaccurate (||I - A J|| >= {normE:.3g})"
    return (
        f"not certified: Kantorovich h = {h:.3g} > 1/2 (eta = {eta:.3g}, omega = {omega:.3g}, "
        f"scaled frame): no root is guaranteed near x"
    )


def certify(geometry: Geometry, lengths: ArrayLike, x: ArrayLike) -> Certificate:
    r"""Kantorovich certificate of an FK answer ``x`` for the system ``f(x) = x^T Q x / 2 + C`` (Eqs. 27, 31, 32, 35).

    Parameters
    ----------
    geometry : Geometry
        Joints ``a_i``, ``b_i`` (mm), parsed once by :func:`isolator.geometry.load_geometry`.
    lengths : array_like, shape (6,) or (..., 6)
        Leg lengths, mm, finite and positive.
    x : array_like, shape (8,) or (..., 8)
        The answer ``(q_r1, q_r2, q_r3, q_r0, q_d1, q_d2, q_d3, q_d0)``, ``q_d = P q_r / 2`` in mm
        (not the scaled frame). Broadcast against ``lengths``.

    Returns
    -------
    Certificate
        Scalars for one answer; arrays of the broadcast batch shape otherwise. ``certified`` is
        ``h <= 1/2``; a failed test is ``certified = False`` with the reason in ``message``, never an
        exception (a singular ``J(x)`` gives ``h = inf``).

    Raises
    ------
    TypeError
        ``geometry`` is not a :class:`~isolator.geometry.Geometry`.
    ValueError
        ``lengths`` or ``x`` of the wrong shape, NaN/inf, non-positive lengths, or shapes that do not
        broadcast; one line naming the argument.

    Notes
    -----
    .. math::
        h = \omega \eta \le \tfrac12 \;\Rightarrow\; \exists!\, x^* \in B(\tilde x, r_+),\;
        |x^* - \tilde x| \le r_- = \frac{1 - \sqrt{1 - 2h}}{\omega},\quad r_+ = \frac{1 + \sqrt{1 - 2h}}{\omega}

    in the scaled frame of the module docstring, with ``J`` of Eq. 35 and the tensor ``J^{-1} Q``.

    References
    ----------
    Zheng et al. (2023), Eqs. 27, 31, 32, 35.
    """
    check_geometry(geometry)
    lengths = check_array(lengths, "lengths", (6,), batch=True, positive=True, unit="mm")
    x = check_array(x, "x (q_r1, q_r2, q_r3, q_r0, q_d1, q_d2, q_d3, q_d0)", (8,), batch=True)
    try:
        shape = np.broadcast_shapes(lengths.shape[:-1], x.shape[:-1])
    except ValueError:
        raise ValueError(f"lengths {lengths.shape} and x {x.shape} do not broadcast over their leading axes") from None
    L = np.broadcast_to(lengths, shape + (6,)).reshape(-1, 6)
    X = np.broadcast_to(x, shape + (8,)).reshape(-1, 8)
    ells = scale_length(L)
    parts = (
        [(ells[0], slice(None))]
        if np.all(ells == ells[0])
        else [(e, np.flatnonzero(ells == e)) for e in np.unique(ells)]
    )
    k: dict[str, Any] = {}
    for e, idx in parts:  # one frame unit per group (a power of two: few groups)
        ke = _kantorovich(geometry, L[idx], X[idx], float(e))
        for name, v in ke.items():
            k.setdefault(name, np.empty((len(X),) + v.shape[1:], dtype=v.dtype))[idx] = v
    k["ell"] = ells
    h, omega, eta = k["h"], k["omega"], k["eta"]
    cert = k["good"] & (h <= 0.5)
    with np.errstate(all="ignore"):
        sq = np.sqrt(np.maximum(1.0 - 2.0 * h, 0.0))
        r_minus = np.where(cert, 2.0 * eta / (1.0 + sq) * (1.0 + _gamma(8)), np.nan)
        r_plus = np.where(cert, (1.0 + sq) / omega * (1.0 - _gamma(8)), 0.0)
    mm, deg = _pose_radii(X, k["xs"], k["ell"], r_plus)
    mm, deg = np.where(cert, mm, 0.0), np.where(cert, deg, 0.0)
    msgs = [
        certificate_message(bool(cert[i]), bool(k["ok"][i]), bool(k["good"][i]), k["normE"][i], h[i], eta[i],
                            omega[i], k["ell"][i], r_minus[i], r_plus[i], mm[i], deg[i])
        for i in range(len(X))
    ]  # fmt: skip
    out = {
        "certified": cert, "h": h, "eta": eta, "lipschitz": omega, "existence_radius": r_minus,
        "uniqueness_radius": r_plus, "unique_radius_mm": mm, "unique_radius_deg": deg, "scale_mm": k["ell"],
        "rounding_margin": k["margin"],
    }  # fmt: skip
    if shape == ():
        vals: dict[str, Any] = {n: (bool(v[0]) if n == "certified" else float(v[0])) for n, v in out.items()}
        return Certificate(**vals, message=msgs[0])
    arrs = {n: v.reshape(shape) for n, v in out.items()}
    return Certificate(**arrs, message=np.array(msgs, dtype=object).reshape(shape))
