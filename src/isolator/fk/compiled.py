r"""The compiled forward-kinematics driver (numba): the public API's ``backend="numba"``, the traces of
Figs. 9-11 and the timing study all run this one driver.

:func:`_make_driver` is the one loop of every compiled method, with the control flow of the NumPy
reference :func:`isolator.fk.reference.drive` (residual test ``max|f| <= f_tol`` before every update,
iteration limit, NaN/inf guard, divergence guard ``max|x| > x_max``, singular pivot) and the update
rules of :mod:`isolator.fk.reference`; it is specialised at compile time per method (``code`` of
:mod:`isolator.fk.methods`) and per trace flag, so the untraced driver the timing study runs has no
trace code at all. Its iterates are the reference's to rounding (checked iterate by iterate in
``tests/fk/test_compiled.py``). Conventions are in ``docs/equations.md``.

The arithmetic (the flat work buffer, ``f`` and ``J`` from the leg vectors, the Newton steps in
rotated unknowns with a 3 x 3 Schur complement, explicit FMAs) is in :mod:`isolator.fk.kernels`.
The driver reads its problem from and writes its answer to the work buffer: the only array that
crosses the call (every array argument of a numba call costs an atomic reference-count increment and
decrement, ~110 ns for the seven arrays of the earlier signature).

References
----------
Zheng et al. (2023), Eqs. 17, 25-36, 40, 46; Sec. 4.3-4.5.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numba import njit, prange
from numpy.typing import ArrayLike, NDArray

from . import methods as M
from .kernels import (
    _CC,
    _DX,
    _F,
    _FN,
    _H,
    _INLINE,
    _J,
    _JIT,
    _U,
    _W,
    _X,
    _XN,
    _XP,
    WORK_SIZE,
    _copy,
    _dq_jacobian,
    _dq_legs,
    _dq_newton_step,
    _euler_legs,
    _euler_newton_step,
    _gauss_inverse_flat,
    _max_abs,
    _pack_joints,
    _pack_pose,
)

FloatArray = NDArray[np.float64]

__all__ = [
    "WORK_SIZE",
    "batch_inputs",
    "solve_one",
    "solve_batch",
    "solve_traced",
    "solve_many",
    "solve_sequence",
]

_NEWTON_DQ = M.METHOD_CODES["newton_dq"]
_BROYDEN = M.METHOD_CODES["broyden"]
_BROYDEN_PAPER = M.METHOD_CODES["broyden_paper"]
_NEWTON_EULER = M.METHOD_CODES["newton_euler"]


# ---------------------------------------------------------------------------------------------
# the driver
# ---------------------------------------------------------------------------------------------
def _make_driver(method: int, traced: bool) -> Any:
    """The compiled driver of one method (a code of :data:`isolator.fk.methods.METHOD_CODES`).

    ``drive(work, f_tol, max_iter, x_max, restart_after, skip_tol, trace) -> (iterations, status,
    max|f| at the returned iterate)``. Its inputs are in the work buffer (:func:`_pack_joints`,
    :func:`_pack_pose`: joints, ``C``, ``l_i^2``, ``x_0`` in the method's unknowns, ``x``, 8, or ``y``,
    6), the returned iterate too (at ``_X``): the only array crossing the call is ``work`` (every array
    argument of a numba call costs an atomic reference-count increment and decrement, ~110 ns for the
    seven arrays of the earlier signature). With ``traced``, row
    ``k`` of ``trace`` (``(max_iter + 1, n + 1)``) receives ``x_k`` and ``max|f(x_k)|``; without,
    ``trace`` is never touched (the code is not compiled in). ``method`` and ``traced`` are
    compile-time constants, so every specialisation contains only its own update rule.
    ``work[WORK_SIZE - 1]`` returns the number of steps that took the Gauss fallback of :func:`_solve6`.
    """
    euler = method == _NEWTON_EULER
    newton = method in (_NEWTON_DQ, _NEWTON_EULER)
    paper = method == _BROYDEN_PAPER
    good = method == _BROYDEN
    n = 6 if euler else 8

    @njit(**_JIT)
    def drive(w, f_tol, max_iter, x_max, restart_after, skip_tol, trace):  # type: ignore[no-untyped-def]
        fallbacks = 0
        if paper:
            _copy(w, _X, _XP, n)
        if euler:
            r = _euler_legs(w, _X, _F)
        else:
            r = _dq_legs(w, _X, _F, True)
        ok = np.isfinite(r)
        if traced:
            for i in range(n):
                trace[0, i] = w[_X + i]
            trace[0, n] = r
        status = M.STATUS_MAX_ITER
        it = max_iter
        if not ok:
            status, it = M.STATUS_NONFINITE, 0
        elif paper or good:
            _dq_jacobian(w, _X)
            if not _gauss_inverse_flat(w, _J, _H):
                status, it = M.STATUS_SINGULAR, 0
        if status == M.STATUS_MAX_ITER:
            bad = 0
            for k in range(max_iter):
                if r <= f_tol:
                    status, it = M.STATUS_CONVERGED, k
                    break
                # ---- the update rule: x_{k+1} into _XN
                if newton:  # Eq. 33 / Sec. 4.4
                    if euler:
                        solved, fb = _euler_newton_step(w)
                    else:
                        solved, fb = _dq_newton_step(w)
                    if fb:
                        fallbacks += 1
                    if not solved:
                        status, it = M.STATUS_SINGULAR, k
                        break
                    for i in range(n):
                        w[_XN + i] = w[_X + i] - w[_DX + i]
                elif paper:  # Eq. 40; s^T U^-1 multiplied out, the rank-one product as s (s^T U^-1 A^-1)
                    if k >= 1:
                        ss = 0.0
                        sx = 0.0
                        sd = 0.0
                        for i in range(n):
                            di = w[_X + i] - w[_XP + i]
                            w[_DX + i] = di
                            ss += di * di
                            sx += di * w[_X + i]
                            sd += di * (w[_X + i] - 2.0 * w[_XP + i])
                        c = -(1.0 + sx / sd) / (2.0 * ss)
                        den = 1.0
                        for i in range(n):
                            w[_U + i] = c * w[_DX + i]
                            den += w[_U + i] * w[_DX + i]
                        for j in range(n):  # s^T U^-1 A^-1
                            w[_W + j] = 0.0
                        for i in range(n):
                            si = w[_U + i]
                            for j in range(n):
                                w[_W + j] += si * w[_H + 8 * i + j]
                        fin = True
                        for i in range(n):
                            si = w[_DX + i] / den
                            for j in range(n):
                                h = w[_H + 8 * i + j] - si * w[_W + j]
                                w[_H + 8 * i + j] = h
                                if not np.isfinite(h):
                                    fin = False
                        if not fin:
                            status, it = M.STATUS_NONFINITE, k
                            break
                    for i in range(n):
                        acc = 0.0
                        for j in range(n):
                            acc += w[_H + 8 * i + j] * w[_CC + j]
                        w[_XN + i] = 0.5 * w[_X + i] - acc
                else:  # Broyden, ours: x_{k+1} = x_k - H_k f_k
                    for i in range(n):
                        acc = 0.0
                        for j in range(n):
                            acc += w[_H + 8 * i + j] * w[_F + j]
                        w[_DX + i] = -acc
                        w[_XN + i] = w[_X + i] - acc
                # ---- the guards
                rx = _max_abs(w, _XN, n)
                if not np.isfinite(rx):
                    status, it = M.STATUS_NONFINITE, k
                    break
                if rx > x_max:
                    status, it = M.STATUS_DIVERGED, k
                    break
                if euler:
                    rn = _euler_legs(w, _XN, _FN)
                else:
                    rn = _dq_legs(w, _XN, _FN, newton)  # broyden_paper: for the eps test only
                if not np.isfinite(rn):
                    status, it = M.STATUS_NONFINITE, k
                    break
                if good:  # restart (fresh J(x_{k+1})^-1) or the rank-one update
                    if rn < r:
                        bad = 0
                    else:
                        bad += 1
                    if bad >= restart_after:
                        _dq_legs(w, _XN, _FN, True)
                        _dq_jacobian(w, _XN)
                        if not _gauss_inverse_flat(w, _J, _H):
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
                                acc += w[_H + 8 * i + j] * (w[_FN + j] - w[_F + j])
                            w[_U + i] = acc
                            den += w[_DX + i] * acc
                            nd += w[_DX + i] * w[_DX + i]
                            nh += acc * acc
                        if abs(den) > skip_tol * np.sqrt(nd) * np.sqrt(nh):
                            for j in range(n):
                                w[_W + j] = 0.0
                            for i in range(n):
                                di = w[_DX + i]
                                for j in range(n):
                                    w[_W + j] += di * w[_H + 8 * i + j]
                            for i in range(n):
                                ci = (w[_DX + i] - w[_U + i]) / den
                                for j in range(n):
                                    w[_H + 8 * i + j] += ci * w[_W + j]
                # ---- accept x_{k+1}
                if paper:
                    _copy(w, _X, _XP, n)
                _copy(w, _XN, _X, n)
                _copy(w, _FN, _F, n)
                r = rn
                if traced:
                    for i in range(n):
                        trace[k + 1, i] = w[_X + i]
                    trace[k + 1, n] = r
            else:
                if r <= f_tol:
                    status = M.STATUS_CONVERGED
        w[WORK_SIZE - 1] = fallbacks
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
    work = np.empty(WORK_SIZE)
    _prepare(
        np.ascontiguousarray(a, dtype=float), np.ascontiguousarray(b, dtype=float),
        np.ascontiguousarray(C, dtype=float), np.ascontiguousarray(lengths, dtype=float), x0, work,
    )  # fmt: skip
    it, st, _ = _TRACED[code](
        work, float(f_tol), int(max_iter), float(x_max), int(restart_after), float(skip_tol), trace
    )
    it = int(it)
    return it, int(st), trace[: it + 1, :n].copy(), trace[: it + 1, n].copy()


# ---------------------------------------------------------------------------------------------
# the lean API (``forward_kinematics(trace=False)``) and the batch (``forward_kinematics_batch``)
# ---------------------------------------------------------------------------------------------
@njit(**_JIT)
def _prepare(a, b, C, lengths, x0, work):  # type: ignore[no-untyped-def]
    """:func:`_pack_joints` and :func:`_pack_pose` from Python (the traced solve)."""
    _pack_joints(a, b, work)
    _pack_pose(C, lengths, x0, x0.shape[0], work)


@njit(**_INLINE)
def solve_packed(method, C, lengths, x0, f_tol, max_iter, x_max, restart_after, skip_tol, out, work):  # type: ignore[no-untyped-def]
    """One untraced solve on a work buffer whose joints are packed (:func:`_pack_joints`): the pose's
    ``C``, ``lengths`` and ``x0`` in, the returned iterate to ``out``; ``(iterations, status, max|f|)``.

    The driver is chosen by ``method`` (a code of :data:`isolator.fk.methods.METHOD_CODES`); every
    consumer of many poses (:func:`solve_many`, :func:`solve_sequence`, the timing study's
    :func:`isolator.fk.timer.time_solves`) packs the joints once and calls this per pose.
    """
    n = out.shape[0]
    _pack_pose(C, lengths, x0, n, work)
    if method == _NEWTON_DQ:
        it, st, r = _drive_newton_dq(work, f_tol, max_iter, x_max, restart_after, skip_tol, work)
    elif method == _BROYDEN:
        it, st, r = _drive_broyden(work, f_tol, max_iter, x_max, restart_after, skip_tol, work)
    elif method == _BROYDEN_PAPER:
        it, st, r = _drive_broyden_paper(work, f_tol, max_iter, x_max, restart_after, skip_tol, work)
    else:
        it, st, r = _drive_newton_euler(work, f_tol, max_iter, x_max, restart_after, skip_tol, work)
    for i in range(n):
        out[i] = work[_X + i]
    return it, st, r


@njit(**_JIT)
def _solve_opts(method, Q, C, a, b, lengths, x0, f_tol, max_iter, x_max, restart_after, skip_tol, out, work):  # type: ignore[no-untyped-def]
    """One untraced solve from scratch (joints packed here); ``broyden``'s ``restart_after``, ``skip_tol``
    passed through. ``Q`` is not read (the leg vectors replace it). ``x0``/``out`` in the method's
    unknowns; returns ``(iterations, status, max|f|)``."""
    _pack_joints(a, b, work)
    return solve_packed(method, C, lengths, x0, f_tol, max_iter, x_max, restart_after, skip_tol, out, work)


@njit(cache=True, error_model="numpy", parallel=True)
def solve_many(method, Q, Cs, a, b, L, X0, f_tol, max_iter, x_max, restart_after, skip_tol, n_blocks, out, iters, status, res):  # type: ignore[no-untyped-def]  # fmt: skip
    """Every pose from its own ``X0[p]``, ``prange`` over ``n_blocks`` contiguous blocks of poses."""
    n = X0.shape[0]
    for blk in prange(n_blocks):
        work = np.empty(WORK_SIZE)
        _pack_joints(a, b, work)
        lo = blk * n // n_blocks
        hi = (blk + 1) * n // n_blocks
        for p in range(lo, hi):
            it, st, r = solve_packed(
                method, Cs[p], L[p], X0[p], f_tol, max_iter, x_max, restart_after, skip_tol, out[p], work
            )
            iters[p] = it
            status[p] = st
            res[p] = r


@njit(**_JIT)
def solve_sequence(method, Q, Cs, a, b, L, X0, f_tol, max_iter, x_max, restart_after, skip_tol, out, iters, status, res):  # type: ignore[no-untyped-def]  # fmt: skip
    """A trajectory, in order: pose ``p`` starts from the answer of pose ``p - 1`` when that one passed the
    residual test, else from its own ``X0[p]`` (pose 0 always from ``X0[0]``)."""
    work = np.empty(WORK_SIZE)
    _pack_joints(a, b, work)
    for p in range(X0.shape[0]):
        x0 = out[p - 1] if p > 0 and status[p - 1] == M.STATUS_CONVERGED else X0[p]
        it, st, r = solve_packed(method, Cs[p], L[p], x0, f_tol, max_iter, x_max, restart_after, skip_tol, out[p], work)
        iters[p] = it
        status[p] = st
        res[p] = r


@njit(**_JIT)
def solve_one(method, Q, C, a, b, lengths, x0, f_tol, max_iter, x_max, out, work):  # type: ignore[no-untyped-def]
    """One untraced solve by method code (:data:`isolator.fk.methods.METHOD_CODES`); ``broyden`` with its defaults.

    ``x0``/``out`` in the method's unknowns; returns ``(iterations, status, max|f|)``.
    """
    return _solve_opts(method, Q, C, a, b, lengths, x0, f_tol, max_iter, x_max, 1, 1e-12, out, work)


def solve_batch(method, Q, Cs, a, b, L, X0, f_tol, max_iter, x_max, n_blocks, out, iters, status, res):  # type: ignore[no-untyped-def]
    """Solve every pose on all threads (:func:`solve_many`, ``broyden`` with its defaults); no timing inside."""
    solve_many(method, Q, Cs, a, b, L, X0, f_tol, max_iter, x_max, 1, 1e-12, n_blocks, out, iters, status, res)
