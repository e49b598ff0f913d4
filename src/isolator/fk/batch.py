r"""Forward kinematics of many poses at once: :func:`forward_kinematics_batch` and its :class:`FKBatch`.

The compiled driver of :mod:`isolator.fk.compiled` (the same kernels and iterates as
``forward_kinematics(..., backend="numba")``) over ``N`` poses, ``numba.prange`` over blocks of poses
on all threads, or in order along a trajectory with ``warm_start="previous"`` (each solve starts from
the previous answer). Every answer is verified as a single call's: the residual test, the IK check of
Eq. 46 within ``leg_tol`` and the Kantorovich certificate (the bounds of
:func:`isolator.fk.certificate.certify`, compiled: :func:`isolator.fk.certificate_kernel.certified_many`). Conventions are in ``docs/equations.md``.

References
----------
Zheng et al. (2023), Sec. 3.4, 4.3-4.4, Eqs. 17, 20, 21, 32-36, 46.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..checks import check_array, check_choice, check_keys
from ..geometry import Geometry, load_geometry
from ..kinematics import leg_lengths
from ..model.quadratic import quadratic_system
from ..quaternion import euler_from_rotation, pose_from_dual_quaternion
from . import methods as M
from .reference import _broyden_options, paper_initial_guess, termination
from .result import TerminationCondition

FloatArray = NDArray[np.float64]

__all__ = ["FKBatch", "forward_kinematics_batch", "WARM_STARTS"]

#: Accepted ``warm_start`` values of :func:`forward_kinematics_batch`.
WARM_STARTS = (None, "previous")


@dataclass(frozen=True, eq=False)
class FKBatch:
    """Outcome of :func:`forward_kinematics_batch` for ``N`` poses (arrays over the poses).

    Attributes
    ----------
    x : ndarray, shape (N, 8)
        Returned iterates as dual quaternions (for ``newton_euler``: the dual quaternion of its pose).
    P : ndarray, shape (N, 3)
        Positions decoded from the returned iterates (Eqs. 20, 21; for ``newton_euler`` ``y[:3]``), mm;
        NaN where the returned iterate has no decodable pose (``q_r = 0``; then ``converged`` is False).
    R : ndarray, shape (N, 3, 3)
        Rotations.
    euler : ndarray, shape (N, 3)
        Euler angles ``(alpha, beta, gamma)`` of ``R`` (Eq. 17), rad (``newton_euler``: its own unknowns).
    converged : ndarray of bool, shape (N,)
        Residual test passed **and** IK of ``(P, R)`` reproduces the lengths within ``leg_tol``.
    certified : ndarray of bool, shape (N,)
        ``converged`` and the Kantorovich certificate of ``x`` holds.
    iterations : ndarray of int, shape (N,)
        Updates of each solve.
    max_residual : ndarray, shape (N,)
        ``max|f|`` of the method's own residuals at the returned iterate.
    leg_error : ndarray, shape (N,)
        ``max_i |l_i(P, R) - l_i|``, mm (``inf`` where no pose could be decoded).
    status : ndarray of str, shape (N,)
        As :attr:`isolator.fk.result.FKResult.status`.
    method : str
    warm_start : str or None
    """

    x: FloatArray
    P: FloatArray
    R: FloatArray
    euler: FloatArray
    converged: NDArray[np.bool_]
    certified: NDArray[np.bool_]
    iterations: NDArray[np.int64]
    max_residual: FloatArray
    leg_error: FloatArray
    status: NDArray[np.str_]
    method: str
    warm_start: str | None


def _initial(x0: ArrayLike | None, n: int) -> FloatArray:
    if x0 is None:
        return np.broadcast_to(paper_initial_guess(), (n, 8)).copy()
    arr = check_array(x0, "x0 (q_r1, q_r2, q_r3, q_r0, q_d1, q_d2, q_d3, q_d0)", (8,), batch=True)
    if arr.ndim == 1:
        arr = np.broadcast_to(arr, (n, 8)).copy()
    if arr.shape != (n, 8):
        raise ValueError(f"x0 must have shape (8,) or (N, 8) = ({n}, 8) as lengths; got {arr.shape}")
    if not np.all(np.any(arr[:, :4] != 0, axis=1)):
        raise ValueError("x0 must have a nonzero real part q_r in every row")
    return np.ascontiguousarray(arr)


def forward_kinematics_batch(
    geometry: Geometry | str,
    lengths: ArrayLike,
    x0: ArrayLike | None = None,
    method: str = "newton_dq",
    tol: float = 1e-4,
    max_iter: int = 100,
    *,
    leg_tol: float = 1e-2,
    warm_start: str | None = None,
    threads: int | None = None,
    **options: Any,
) -> FKBatch:
    r"""Forward kinematics of ``N`` poses by the compiled driver (Sec. 3.4, Eqs. 32-40; Sec. 4.4, Eq. 46).

    Parameters
    ----------
    geometry : Geometry or str
        Joints, mm (a name is loaded once by :func:`isolator.geometry.load_geometry`).
    lengths : array_like, shape (N, 6)
        Leg lengths, mm; finite and positive.
    x0 : array_like, shape (8,) or (N, 8), optional
        Initial dual quaternions (one for all poses, or one per pose); ``None``: the paper's guess of Sec. 4.3.
    method : str
        One of :data:`isolator.fk.methods.COMPILED_METHODS`.
    tol, max_iter, leg_tol
        As :func:`isolator.fk.reference.forward_kinematics`.
    warm_start : {None, "previous"}
        ``None``: every pose from its own ``x0`` (in parallel). ``"previous"``: a trajectory, solved in
        order; pose ``p`` starts from the answer of pose ``p - 1`` when that one passed the residual test,
        else from its own ``x0[p]``.
    threads : int, optional
        Number of blocks of poses for ``prange`` (default: ``os.cpu_count()``); ignored with ``warm_start``.
    **options
        ``restart_after``, ``skip_tol`` for ``broyden`` (:class:`isolator.fk.reference.Broyden`).

    Returns
    -------
    FKBatch

    Raises
    ------
    ValueError
        Bad ``lengths``, ``x0``, ``method``, ``tol``, ``max_iter``, ``leg_tol``, ``warm_start``,
        ``threads`` or an unknown option; one line naming it, before any work.
    """
    if method not in M.COMPILED_METHODS:
        raise ValueError(f"method must be one of {', '.join(M.COMPILED_METHODS)}; got {method!r}")
    check_keys(options, M.REGISTRY[method].options, f"forward_kinematics_batch(method={method!r})")
    if warm_start is not None:
        check_choice(warm_start, "warm_start", ("previous",))
    L = check_array(lengths, "lengths", (6,), batch=True, positive=True, unit="mm")
    if L.ndim != 2:
        raise ValueError(f"lengths must have shape (N, 6) in mm; got {L.shape}")
    n = L.shape[0]
    X0 = _initial(x0, n)
    cond = termination(tol, max_iter, leg_tol)
    if threads is None:
        threads = os.cpu_count() or 1
    if isinstance(threads, bool) or not isinstance(threads, (int, np.integer)) or threads < 1:
        raise ValueError(f"threads must be a positive integer; got {threads!r}")
    restart_after, skip_tol = _broyden_options(options)
    g = load_geometry(geometry)
    return _solve(g, L, X0, method, cond, warm_start, int(threads), restart_after, skip_tol)


def _solve(
    g: Geometry, L: FloatArray, X0: FloatArray, method: str, cond: TerminationCondition,
    warm_start: str | None, threads: int, restart_after: int, skip_tol: float,
) -> FKBatch:  # fmt: skip
    from .certificate_kernel import certified_many
    from .compiled import batch_inputs, solve_many, solve_sequence
    from .lean import euler_poses, euler_starts

    n = L.shape[0]
    euler = M.REGISTRY[method].unknowns == "euler"
    Q, _ = quadratic_system(g, np.ones(6))  # Q depends on the joints only (Eq. 32)
    Qc, Cs, a, b, L = batch_inputs(Q, g.a, g.b, L)
    if euler:  # y_0 of each x_0 as the single call computes it (isolator.fk.lean)
        Z0 = np.empty((n, 6))
        euler_starts(X0, Z0)
    else:
        Z0 = X0
    out = np.empty_like(Z0)
    iters = np.zeros(n, dtype=np.int64)
    status = np.zeros(n, dtype=np.int64)
    res = np.zeros(n)
    code = M.METHOD_CODES[method]
    args = (code, Qc, Cs, a, b, L, Z0, cond.f_tol, cond.max_iter, cond.x_max, restart_after, skip_tol)
    if n == 0:
        pass
    elif warm_start == "previous":
        solve_sequence(*args, out, iters, status, res)
    else:
        solve_many(*args, min(threads, n), out, iters, status, res)
    with np.errstate(all="ignore"):
        if euler:
            P, R, x = np.empty((n, 3)), np.empty((n, 3, 3)), np.empty((n, 8))
            euler_poses(out, P, R, x)
            eul = out[:, 3:].copy()
        else:
            x = out
            P, R = pose_from_dual_quaternion(x)
            eul = euler_from_rotation(R)
        ok = np.all(np.isfinite(P), axis=1) & np.all(np.isfinite(R), axis=(1, 2))
        leg_err = np.full(n, np.inf)
        if np.any(ok):
            leg_err[ok] = np.max(np.abs(leg_lengths(g, P[ok], R[ok]) - L[ok]), axis=1)
    passed = status == M.STATUS_CONVERGED
    converged = passed & (leg_err <= cond.leg_tol)
    names = np.array(M.STATUS_NAMES, dtype=object)[status].astype(str)
    names[passed & ~converged] = "leg_check_failed"
    certified = np.zeros(n, dtype=bool)
    if np.any(converged):  # the compiled certificate (isolator.fk.certificate_kernel), in parallel
        certified[converged] = certified_many(g, L[converged], x[converged])
    return FKBatch(
        x=x, P=P, R=R, euler=eul, converged=converged, certified=certified, iterations=iters,
        max_residual=res, leg_error=leg_err, status=names, method=method, warm_start=warm_start,
    )  # fmt: skip
