r"""The lean single call: ``forward_kinematics(..., backend="numba", trace=False)`` in one compiled call.

:func:`lean_kernel` runs the untraced compiled driver (:mod:`isolator.fk.compiled`, the same iterates
as the traced run), decodes the pose of the returned iterate (Eqs. 20, 21), computes the IK check of
Eq. 46 and the dual-quaternion residual, and the Kantorovich certificate
(:func:`isolator.fk.certificate_kernel.kantorovich_one`), all into one output buffer; :func:`run_lean`
turns that into the :class:`~isolator.fk.result.FKResult` that :func:`isolator.fk.result.finish` would
build, with the same fields, values and messages. Anything unusual (an iterate without a decodable
pose) goes through ``finish``. The pose and the leg error are computed by loops here and by NumPy in
``finish``: they agree to rounding (``tests/fk/test_batch.py``, ``tests/fk/test_lean.py``).

Where the time goes (issue 15: <= 20 us per call from Python, verification and certificate
included): the per-geometry constants (``Q``, the joints, the certificate's scaled tensors and
products) are packed into one cached array, so the compiled call takes 11 arguments; the result's
arrays are disjoint views of the one output buffer, and the two frozen result objects are filled
without their ``__init__`` (no checks to repeat: every value comes from the kernel).

References
----------
Zheng et al. (2023), Eqs. 17, 20, 21, 32-36, 46.
"""

from __future__ import annotations

import math
from functools import lru_cache
from typing import Any

import numpy as np
from numba import njit

from ..geometry import Geometry
from . import methods as M
from .certificate import Certificate, _row_scale, _scaled_q, certificate_message
from .certificate_kernel import WORK_ROWS, kantorovich_one
from .compiled import WORK_SIZE, _solve_opts
from .kernels import rotation_eq17
from .result import FKResult, Problem, TerminationCondition, finish, outcome_message

__all__ = ["lean_kernel", "run_lean", "OUT_SIZE"]

_NUMBA_OPS = {"backend": "numba: operation counts are recorded by the numpy backend"}
_NEWTON_EULER = M.METHOD_CODES["newton_euler"]

#: Layout of the ``out`` buffer of :func:`lean_kernel` (offsets, float64): the returned dual quaternion, the
#: pose, the scalars, the certificate (:func:`~isolator.fk.certificate_kernel.kantorovich_one`'s first 11),
#: newton_euler's ``y``, and a copy of the returned iterate for ``iterates`` and for ``native_iterates``.
_X, _P, _R, _S, _CERT, _Y, _ITS, _NAT = 0, 8, 11, 20, 26, 37, 43, 51
OUT_SIZE = 59
#: ``out[_S:_S + 6]``: iterations, status, max|f| (the solver's), decodable (1/0), leg error (mm), max|f| of Eq. 32
_IT, _ST, _RES, _OK, _LEG, _FDQ = range(_S, _S + 6)

#: The last (geometry, ell, constants) of :func:`run_lean` (a Geometry is frozen: identity is enough).
_LAST: list[tuple[Any, float, tuple[Any, ...]]] = []


#: Layout of the packed constants of :func:`_constants` (offsets, float64): ``Q`` (8, 8, 8) of Eq. 32, ``a``,
#: ``b`` (6, 3), ``|a_i|^2 + |b_i|^2`` (6), the certificate's ``Qs``, ``Qmag`` (8, 8, 8), ``q`` (8), ``P`` (36, 36)
#: and row scales (8) (:func:`isolator.fk.certificate._scaled_q`). One array: one argument of the compiled call.
_KQ, _KA, _KB, _KAB, _KQS, _KQM, _KQN, _KP, _KS = 0, 512, 530, 548, 556, 1068, 1580, 1588, 2884
_K_SIZE = 2892


@lru_cache(maxsize=64)
def _constants(a_bytes: bytes, b_bytes: bytes, ell: float) -> tuple[Any, Any]:
    """The packed constants (layout above) of one geometry and frame unit ``ell``, and ``Q``; cached."""
    from ..model.quadratic import _cached_q

    a = np.frombuffer(a_bytes, dtype=np.float64).reshape(6, 3)
    b = np.frombuffer(b_bytes, dtype=np.float64).reshape(6, 3)
    Q = _cached_q(a_bytes, b_bytes)
    Qs, Qmag, qn, P = _scaled_q(a_bytes, b_bytes, ell)
    ab = np.sum(a * a, axis=1) + np.sum(b * b, axis=1)
    K = np.concatenate([v.ravel() for v in (Q, a, b, ab, np.zeros(2), Qs, Qmag, qn, P, _row_scale(ell))])
    if K.shape != (_K_SIZE,):  # pragma: no cover - the layout above
        raise RuntimeError(f"packed constants: {K.shape[0]} floats, the layout has {_K_SIZE}")
    K.setflags(write=False)
    return K, Q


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
    R[0, 0], R[0, 1], R[0, 2], R[1, 0], R[1, 1], R[1, 2], R[2, 0], R[2, 1], R[2, 2] = rotation_eq17(
        sa, ca, sb, cb, sg, cg
    )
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
def lean_kernel(method, K, ell, lengths, x0, f_tol, max_iter, x_max, restart_after, skip_tol, out):  # type: ignore[no-untyped-def]
    """Solve, decode, verify, certify into ``out`` (:data:`OUT_SIZE`,; offsets above), with the packed constants
    ``K`` of :func:`_constants`. ``x0`` is a dual quaternion for every method (``newton_euler`` starts from its
    pose, :func:`euler_start`); returns False (and does nothing else) if it has no pose there. ``out[_X:]`` is
    the returned dual quaternion (for ``newton_euler`` that of its pose)."""
    Q = K[_KQ:_KA].reshape((8, 8, 8))
    a = K[_KA:_KB].reshape((6, 3))
    b = K[_KB:_KAB].reshape((6, 3))
    C = np.zeros(8)
    Cabs = np.zeros(8)
    for i in range(6):
        l2 = lengths[i] * lengths[i]
        C[i] = K[_KAB + i] - l2
        Cabs[i] = K[_KAB + i] + l2
    C[6] = -1.0
    work = np.empty(WORK_SIZE)
    xout = out[_X : _X + 8]
    R = out[_R : _R + 9].reshape((3, 3))
    if method == _NEWTON_EULER:
        z0 = np.empty(6)
        if not euler_start(x0, z0):
            return False
        y = out[_Y : _Y + 6]
        it, st, r = _solve_opts(
            method, Q, C, a, b, lengths, z0, f_tol, max_iter, x_max, restart_after, skip_tol, y, work
        )
        ok = euler_pose(y, out[_P : _P + 3], R, xout)
        for i in range(6):
            ok = ok and np.isfinite(y[i])
            out[_NAT + i] = y[i]
    else:
        it, st, r = _solve_opts(
            method, Q, C, a, b, lengths, x0, f_tol, max_iter, x_max, restart_after, skip_tol, xout, work
        )
        ok = _decode(xout, out[_P : _P + 3], R)
        for i in range(8):
            out[_NAT + i] = xout[i]
    for i in range(8):
        out[_ITS + i] = xout[i]
    out[_IT], out[_ST], out[_RES] = it, st, r
    out[_OK] = 1.0 if ok else 0.0
    if ok:
        verify(K, a, b, C, Cabs, lengths, ell, out)
    return True


@njit(cache=True, error_model="numpy")
def verify(K, a, b, C, Cabs, lengths, ell, out):  # type: ignore[no-untyped-def]
    """IK check (Eq. 46), ``max|f|`` of Eq. 32 and the certificate of the decoded answer ``out[_X:]`` into ``out``."""
    x = out[_X : _X + 8]
    P = out[_P : _P + 3]
    R = out[_R : _R + 9]
    le = 0.0
    for i in range(6):
        s = 0.0
        for j in range(3):
            v = P[j] + R[3 * j] * a[i, 0] + R[3 * j + 1] * a[i, 1] + R[3 * j + 2] * a[i, 2] - b[i, j]
            s += v * v
        e = abs(np.sqrt(s) - lengths[i])
        if not (e <= le):
            le = e
    out[_LEG] = le
    Cs = np.empty(8)
    Ca = np.empty(8)
    for i in range(8):
        Cs[i] = K[_KS + i] * C[i]
        Ca[i] = K[_KS + i] * Cabs[i]
    cert = np.empty(12)
    kantorovich_one(K[_KQS:_KQM].reshape((8, 8, 8)), K[_KQM:_KQN].reshape((8, 8, 8)), K[_KQN:_KP],
                    K[_KP:_KS].reshape((36, 36)), Cs, Ca, x, ell, cert, np.empty((WORK_ROWS, 8)))  # fmt: skip
    for i in range(11):
        out[_CERT + i] = cert[i]
    out[_FDQ] = cert[11]


def _finish(pb: Problem, Q: Any, dq: Any, native: Any, hist: Any, n_it: int, status: int, pose: Any) -> FKResult:
    """The general path (:func:`isolator.fk.result.finish`) for an answer without a finite pose."""
    from dataclasses import replace

    from ..model.quadratic import quadratic_system

    pb = replace(pb, Q=Q.copy(), C=quadratic_system(pb.g, pb.lengths)[1])
    return finish(pb, dq, native, hist, n_it, status, dict(_NUMBA_OPS), "numba", pose=pose, trace=False)


def run_lean(
    method: str, g: Geometry, lengths: Any, x0: Any, cond: TerminationCondition, restart_after: int,
    skip_tol: float, length_sum: float | None = None,
) -> FKResult:  # fmt: skip
    """The :class:`FKResult` of validated arguments by :func:`lean_kernel` (``newton_euler`` starts from the pose
    of ``x0``). ``length_sum``: ``sum(lengths)`` if the caller has it (the frame unit of the certificate)."""
    L = lengths
    if length_sum is None:
        length_sum = sum(L.tolist())
    ell = 2.0 ** round(math.log2(length_sum / 6.0))  # isolator.fk.certificate.scale_length (np.mean: the same sum)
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
    out = np.empty(OUT_SIZE)
    if not lean_kernel(M.METHOD_CODES[method], consts[0], ell, L, x0, cond.f_tol, cond.max_iter, cond.x_max,
                       restart_after, skip_tol, out):  # fmt: skip
        raise ValueError("x0 has no pose (q_r = 0)")
    v = out[_S:_Y].tolist()
    n_it, status = int(v[0]), int(v[1])
    euler = method == "newton_euler"
    if v[_OK - _S] == 0.0:  # no finite pose: the general path
        pb = Problem(method, g, L, None, None, x0, cond)  # type: ignore[arg-type]
        hist = out[_RES : _RES + 1].copy()
        if euler:
            from ..quaternion import dual_quaternion_from_pose, rotation_from_euler

            y = out[_Y : _Y + 6].copy()
            P, R = np.array(y[:3]), rotation_from_euler(y[3:])
            with np.errstate(all="ignore"):
                dq = dual_quaternion_from_pose(P, R)
            return _finish(pb, consts[1], dq[None], y[None], hist, n_it, status, (P, R))
        x = out[_X : _X + 8].copy()
        return _finish(pb, consts[1], x[None], x[None], hist, n_it, status, None)
    return _result(out, v, method, n_it, status, 6 if euler else 8, cond, ell)


_new, _set = object.__new__, object.__setattr__


def _result(
    out: Any, v: list[float], method: str, n_it: int, status: int, n: int, cond: TerminationCondition, ell: float
) -> FKResult:
    """The :class:`FKResult` (and :class:`~isolator.fk.certificate.Certificate`) that :func:`isolator.fk.result.finish`
    would build from the decoded ``out`` of :func:`lean_kernel` (``v = out[_S:_Y]`` as floats): the same fields,
    values and messages; the arrays
    are disjoint views of ``out``, the objects are filled without ``__init__`` (frozen dataclasses, no checks to run).
    """
    leg_error = v[_LEG - _S]
    ok, good, normE, eta, omega, h, margin, r_minus, r_plus, mm, deg = v[_CERT - _S :]
    ok, good = ok == 1.0, good == 1.0
    name, text, converged = outcome_message(status, n_it, leg_error, cond)
    cok = good and h <= 0.5
    cert = _new(Certificate)
    _set(cert, "__dict__", {
        "certified": cok, "h": h, "eta": eta, "lipschitz": omega, "existence_radius": r_minus,
        "uniqueness_radius": r_plus, "unique_radius_mm": mm, "unique_radius_deg": deg, "scale_mm": ell,
        "rounding_margin": margin,
        "message": certificate_message(cok, ok, good, normE, h, eta, omega, ell, r_minus, r_plus, mm, deg),
    })  # fmt: skip
    certified = converged and cok
    r = _new(FKResult)
    _set(r, "__dict__", {
        "x": out[_X : _X + 8], "P": out[_P : _P + 3], "R": out[_R : _R + 9].reshape(3, 3), "converged": converged,
        "iterations": n_it, "residual_history": out[_RES : _RES + 1], "message": text, "method": method,
        "leg_error": leg_error, "status": name, "iterates": out[None, _ITS : _ITS + 8],
        "native_iterates": out[None, _NAT : _NAT + n], "dq_residual_history": out[_FDQ : _FDQ + 1],
        "operations": dict(_NUMBA_OPS), "backend": "numba", "certified": certified,
        "unique_radius_mm": mm if certified else 0.0, "unique_radius_deg": deg if certified else 0.0,
        "certificate": cert, "other_mode_mm": None, "other_mode_deg": None, "assembly_modes": None,
    })  # fmt: skip
    return r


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
