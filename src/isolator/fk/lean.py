r"""The lean single call: ``forward_kinematics(..., backend="numba", trace=False)`` in one compiled call.

:func:`lean_kernel` runs the untraced compiled driver (:mod:`isolator.fk.compiled`, the same iterates
as the traced run), decodes the pose of the returned iterate (Eqs. 20, 21), computes the IK check of
Eq. 46 and the dual-quaternion residual, and the Kantorovich certificate
(:func:`isolator.fk.certificate_kernel.kantorovich_one`); :func:`run_lean` turns that into the
:class:`~isolator.fk.result.FKResult` that :func:`isolator.fk.result.finish` would build, with the
same message. Anything unusual (an iterate without a decodable pose) goes through ``finish``.
Per-geometry constants (``|a_i|^2 + |b_i|^2``, the scaled tensors) are cached. The pose and the leg
error are computed by loops here and by NumPy in ``finish``: they agree to rounding
(``tests/fk/test_batch.py``).

References
----------
Zheng et al. (2023), Eqs. 17, 20, 21, 32-36, 46.
"""

from __future__ import annotations

import math
from dataclasses import replace
from functools import lru_cache
from typing import Any

import numpy as np
from numba import njit

from ..geometry import Geometry
from . import methods as M
from .certificate import Certificate, _row_scale, _scaled_q, certificate_message
from .certificate_kernel import kantorovich_one
from .compiled import _solve_opts
from .result import FKResult, Problem, finish, outcome_message

__all__ = ["lean_kernel", "run_lean"]

_NUMBA_OPS = {"backend": "numba: operation counts are recorded by the numpy backend"}
_NEWTON_EULER = M.METHOD_CODES["newton_euler"]


#: The last (geometry, ell, constants) of :func:`run_lean` (a Geometry is frozen: identity is enough).
_LAST: list[tuple[Any, float, tuple[Any, ...]]] = []


@lru_cache(maxsize=64)
def _constants(a_bytes: bytes, b_bytes: bytes, ell: float) -> tuple[Any, ...]:
    from ..model.quadratic import _cached_q

    a = np.frombuffer(a_bytes, dtype=np.float64).reshape(6, 3).copy()
    b = np.frombuffer(b_bytes, dtype=np.float64).reshape(6, 3).copy()
    Qs, Qmag = _scaled_q(a_bytes, b_bytes, ell)
    ab = np.sum(a * a, axis=1) + np.sum(b * b, axis=1)
    return np.ascontiguousarray(_cached_q(a_bytes, b_bytes)), a, b, ab, Qs, Qmag, _row_scale(ell)


@njit(cache=True, error_model="numpy", inline="always")
def _decode(x, P, R):  # type: ignore[no-untyped-def]
    """Pose of a dual quaternion (Eqs. 20, 21, :func:`isolator.quaternion.pose_from_dual_quaternion`); False if
    it has none (``q_r = 0``) or it is not finite."""
    n2 = x[0] * x[0] + x[1] * x[1] + x[2] * x[2] + x[3] * x[3]
    # P = Im(2 q_d q_r*) / n2 (Eq. 21), R of q_r / |q_r| (Eq. 20); quaternions (q1, q2, q3, q0)
    d1, d2, d3, d0 = x[4], x[5], x[6], x[7]
    r1, r2, r3, r0 = -x[0], -x[1], -x[2], x[3]
    P[0] = 2.0 * (d0 * r1 + d1 * r0 + d2 * r3 - d3 * r2) / n2
    P[1] = 2.0 * (d0 * r2 - d1 * r3 + d2 * r0 + d3 * r1) / n2
    P[2] = 2.0 * (d0 * r3 + d1 * r2 - d2 * r1 + d3 * r0) / n2
    nq = np.sqrt(n2)
    q1, q2, q3, q0 = x[0] / nq, x[1] / nq, x[2] / nq, x[3] / nq
    R[0, 0] = 2 * q0 * q0 + 2 * q1 * q1 - 1
    R[0, 1] = 2 * q1 * q2 - 2 * q0 * q3
    R[0, 2] = 2 * q1 * q3 + 2 * q0 * q2
    R[1, 0] = 2 * q1 * q2 + 2 * q0 * q3
    R[1, 1] = 2 * q0 * q0 + 2 * q2 * q2 - 1
    R[1, 2] = 2 * q2 * q3 - 2 * q0 * q1
    R[2, 0] = 2 * q1 * q3 - 2 * q0 * q2
    R[2, 1] = 2 * q2 * q3 + 2 * q0 * q1
    R[2, 2] = 2 * q0 * q0 + 2 * q3 * q3 - 1
    ok = n2 > 0.0
    for i in range(3):
        ok = ok and np.isfinite(P[i])
        for j in range(3):
            ok = ok and np.isfinite(R[i, j])
    return ok


@njit(cache=True, error_model="numpy")
def euler_start(x0, y0):  # type: ignore[no-untyped-def]
    """``y_0 = (P, alpha, beta, gamma)`` of a dual quaternion ``x0`` (Eqs. 20, 21, the inverse of Eq. 17,
    :func:`isolator.quaternion.euler_from_rotation`); False if ``x0`` has no pose."""
    P = np.empty(3)
    R = np.empty((3, 3))
    if not _decode(x0, P, R):
        return False
    y0[0], y0[1], y0[2] = P[0], P[1], P[2]
    y0[3] = np.arctan2(R[2, 1], R[2, 2])
    y0[4] = -np.arcsin(min(max(R[2, 0], -1.0), 1.0))
    y0[5] = np.arctan2(R[1, 0], R[0, 0])
    return True


@njit(cache=True, error_model="numpy")
def euler_pose(y, P, R, x):  # type: ignore[no-untyped-def]
    """``P = y[:3]``, ``R`` of Eq. 17 and the unit dual quaternion ``x`` of the pose (Shepperd's quaternion,
    ``q0 >= 0``, ``q_d = [P, 0] q_r / 2``: :func:`isolator.quaternion.dual_quaternion_from_pose`)."""
    sa, ca = np.sin(y[3]), np.cos(y[3])
    sb, cb = np.sin(y[4]), np.cos(y[4])
    sg, cg = np.sin(y[5]), np.cos(y[5])
    R[0, 0], R[0, 1], R[0, 2] = cb * cg, sa * sb * cg - ca * sg, ca * sb * cg + sa * sg
    R[1, 0], R[1, 1], R[1, 2] = cb * sg, ca * cg + sa * sb * sg, -sa * cg + ca * sb * sg
    R[2, 0], R[2, 1], R[2, 2] = -sb, sa * cb, ca * cb
    P[0], P[1], P[2] = y[0], y[1], y[2]
    tr = R[0, 0] + R[1, 1] + R[2, 2]
    k, best = 3, tr
    for i in range(3):
        if R[i, i] > best:
            k, best = i, R[i, i]
    if k == 3:
        t = np.sqrt(1.0 + tr) * 2.0
        q1, q2, q3, q0 = (R[2, 1] - R[1, 2]) / t, (R[0, 2] - R[2, 0]) / t, (R[1, 0] - R[0, 1]) / t, 0.25 * t
    elif k == 0:
        t = np.sqrt(1.0 + R[0, 0] - R[1, 1] - R[2, 2]) * 2.0
        q1, q2, q3, q0 = 0.25 * t, (R[0, 1] + R[1, 0]) / t, (R[0, 2] + R[2, 0]) / t, (R[2, 1] - R[1, 2]) / t
    elif k == 1:
        t = np.sqrt(1.0 - R[0, 0] + R[1, 1] - R[2, 2]) * 2.0
        q1, q2, q3, q0 = (R[0, 1] + R[1, 0]) / t, 0.25 * t, (R[1, 2] + R[2, 1]) / t, (R[0, 2] - R[2, 0]) / t
    else:
        t = np.sqrt(1.0 - R[0, 0] - R[1, 1] + R[2, 2]) * 2.0
        q1, q2, q3, q0 = (R[0, 2] + R[2, 0]) / t, (R[1, 2] + R[2, 1]) / t, 0.25 * t, (R[1, 0] - R[0, 1]) / t
    nq = np.sqrt(q1 * q1 + q2 * q2 + q3 * q3 + q0 * q0)
    sgn = -1.0 if q0 / nq < 0 else 1.0
    q1, q2, q3, q0 = sgn * q1 / nq, sgn * q2 / nq, sgn * q3 / nq, sgn * q0 / nq
    x[0], x[1], x[2], x[3] = q1, q2, q3, q0
    # [P, 0] q_r = (q0 P + P x q_v, -P . q_v)
    x[4] = 0.5 * (q0 * P[0] + (P[1] * q3 - P[2] * q2))
    x[5] = 0.5 * (q0 * P[1] + (P[2] * q1 - P[0] * q3))
    x[6] = 0.5 * (q0 * P[2] + (P[0] * q2 - P[1] * q1))
    x[7] = 0.5 * (-(P[0] * q1 + P[1] * q2 + P[2] * q3))
    ok = True
    for i in range(8):
        ok = ok and np.isfinite(x[i])
    return ok


@njit(cache=True, error_model="numpy")
def lean_kernel(
    method,
    Q,
    a,
    b,
    ab,
    lengths,
    x0,
    f_tol,
    max_iter,
    x_max,
    restart_after,
    skip_tol,
    Qs,
    Qmag,
    srow,
    ell,
    xout,
    P,
    R,
    res,
):  # type: ignore[no-untyped-def]
    """Solve, decode, verify, certify. ``res = (iterations, status, max|f|, decodable, leg_error, max|f_dq|,
    11 certificate quantities, newton_euler's y (6))``; ``xout`` (8,) the returned dual quaternion (for
    ``newton_euler`` that of its pose), ``P`` (3,), ``R`` (3, 3)."""
    C = np.zeros(8)
    Cabs = np.zeros(8)
    for i in range(6):
        l2 = lengths[i] * lengths[i]
        C[i] = ab[i] - l2
        Cabs[i] = ab[i] + l2
    C[6] = -1.0
    work = np.empty(6 * 64 + 8 * 8)
    it, st, r = _solve_opts(
        method, Q, C, a, b, lengths, x0, f_tol, max_iter, x_max, restart_after, skip_tol, xout, work
    )
    res[0], res[1], res[2] = it, st, r
    if method == _NEWTON_EULER:
        y = xout[:6].copy()
        ok = euler_pose(y, P, R, xout)
        for i in range(6):
            ok = ok and np.isfinite(y[i])
        for i in range(6):
            res[17 + i] = y[i]
    else:
        ok = _decode(xout, P, R)
    res[3] = 1.0 if ok else 0.0
    if not ok:
        return
    verify(Q, a, b, C, Cabs, lengths, xout, P, R, Qs, Qmag, srow, ell, res)


@njit(cache=True, error_model="numpy")
def verify(Q, a, b, C, Cabs, lengths, x, P, R, Qs, Qmag, srow, ell, res):  # type: ignore[no-untyped-def]
    """IK check (Eq. 46), ``max|f|`` of Eq. 32 and the certificate of a decoded answer into ``res[4:]``."""
    le = 0.0
    for i in range(6):
        s = 0.0
        for j in range(3):
            v = P[j] + R[j, 0] * a[i, 0] + R[j, 1] * a[i, 1] + R[j, 2] * a[i, 2] - b[i, j]
            s += v * v
        e = abs(np.sqrt(s) - lengths[i])
        if not (e <= le):
            le = e
    res[4] = le
    fm = 0.0
    for i in range(8):
        acc = 0.0
        for j in range(8):
            for k in range(8):
                acc += x[j] * Q[i, j, k] * x[k]
        fi = abs(0.5 * acc + C[i])
        if not (fi <= fm):
            fm = fi
    res[5] = fm
    kantorovich_one(Qs, Qmag, srow * C, srow * Cabs, x, ell, res[6:])


def _finish(pb: Problem, Q: Any, dq: Any, native: Any, res: Any, n_it: int, status: int, pose: Any) -> FKResult:
    from ..model.quadratic import quadratic_system

    pb = replace(pb, Q=Q.copy(), C=quadratic_system(pb.g, pb.lengths)[1])
    return finish(pb, dq, native, res[2:3].copy(), n_it, status, dict(_NUMBA_OPS), "numba", pose=pose, trace=False)


def run_lean(pb: Problem, restart_after: int, skip_tol: float) -> FKResult:
    """The :class:`FKResult` of ``pb`` by :func:`lean_kernel` (``newton_euler`` starts from the pose of ``pb.x0``)."""
    g: Geometry = pb.g
    L, cond = pb.lengths, pb.cond
    ell = 2.0 ** round(math.log2(sum(L.tolist()) / 6.0))  # isolator.fk.certificate.scale_length (np.mean: the same sum)
    last = _LAST[0] if _LAST else None
    if last is not None and last[0] is g and last[1] == ell:  # the same Geometry object again (a controller)
        consts = last[2]
    else:
        consts = _constants(
            np.ascontiguousarray(g.a, dtype=np.float64).tobytes(),
            np.ascontiguousarray(g.b, dtype=np.float64).tobytes(),
            ell,
        )
        _LAST[:] = [(g, ell, consts)]
    Q, a, b, ab, Qs, Qmag, srow = consts
    euler = pb.method == "newton_euler"
    z0 = pb.x0
    if euler:
        z0 = np.empty(6)
        if not euler_start(pb.x0, z0):  # pragma: no cover - _check_x0 rejects q_r = 0
            raise ValueError("x0 has no pose (q_r = 0)")
    xout, P, R, res = np.empty(8), np.empty(3), np.empty((3, 3)), np.zeros(23)
    code = M.METHOD_CODES[pb.method]
    lean_kernel(code, Q, a, b, ab, L, z0, cond.f_tol, cond.max_iter, cond.x_max, restart_after, skip_tol,
                Qs, Qmag, srow, ell, xout, P, R, res)  # fmt: skip
    n_it, status = int(res[0]), int(res[1])
    if euler and res[3] == 0.0:  # no finite pose: the general path
        from ..quaternion import dual_quaternion_from_pose, rotation_from_euler

        y = res[17:23].copy()
        P, R = np.array(y[:3]), rotation_from_euler(y[3:])
        with np.errstate(all="ignore"):
            dq = dual_quaternion_from_pose(P, R)
        return _finish(pb, Q, dq[None], y[None], res, n_it, status, (P, R))
    if euler:
        native = res[None, 17:23].copy()
    elif res[3] == 0.0:  # no decodable pose: finish's fallback to x0
        return _finish(pb, Q, xout[None], xout[None], res, n_it, status, None)
    else:
        native = xout[None].copy()
    leg_error = float(res[4])
    name, text, converged = outcome_message(status, n_it, leg_error, cond)
    ok, good = bool(res[6]), bool(res[7])
    normE, eta, omega, h, margin, r_minus, r_plus, mm, deg = res[8:17].tolist()
    cok = good and h <= 0.5
    cert = Certificate(
        certified=cok, h=h, eta=eta, lipschitz=omega, existence_radius=r_minus, uniqueness_radius=r_plus,
        unique_radius_mm=mm, unique_radius_deg=deg, scale_mm=ell, rounding_margin=margin,
        message=certificate_message(cok, ok, good, normE, h, eta, omega, ell, r_minus, r_plus, mm, deg),
    )  # fmt: skip
    certified = converged and cok
    return FKResult(
        x=xout, P=P, R=R, converged=converged, iterations=n_it, residual_history=res[2:3].copy(), message=text,
        method=pb.method, leg_error=leg_error, status=name, iterates=xout[None].copy(),
        native_iterates=native, dq_residual_history=res[5:6].copy(), operations=dict(_NUMBA_OPS),
        backend="numba", certified=certified, unique_radius_mm=mm if certified else 0.0,
        unique_radius_deg=deg if certified else 0.0, certificate=cert,
    )  # fmt: skip


@njit(cache=True, error_model="numpy")
def euler_starts(X0, Y0):  # type: ignore[no-untyped-def]
    """:func:`euler_start` of every row of ``X0`` (N, 8) into ``Y0`` (N, 6); False if a row has no pose."""
    ok = True
    for p in range(X0.shape[0]):
        ok = euler_start(X0[p], Y0[p]) and ok
    return ok


@njit(cache=True, error_model="numpy")
def euler_poses(Y, P, R, X):  # type: ignore[no-untyped-def]
    """:func:`euler_pose` of every row of ``Y`` (N, 6): ``P`` (N, 3), ``R`` (N, 3, 3), ``X`` (N, 8)."""
    for p in range(Y.shape[0]):
        euler_pose(Y[p], P[p], R[p], X[p])
