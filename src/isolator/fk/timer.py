r"""Timing of the compiled FK driver on one footing (Sec. 4.4, claim F4): the cycle timer, timed solves, flop counts.

The timer is the CPU time-stamp counter (``llvm.readcyclecounter``, fenced by ``lfence`` on x86) read
inside the compiled loop (:func:`time_solves`), so no Python call overhead and no JIT compilation
enters; ticks are converted to nanoseconds with a frequency calibrated against
``time.perf_counter_ns`` (:func:`tick_frequency_hz`). What is timed is one call of the untraced
compiled driver (:func:`isolator.fk.compiled.solve_packed`) on precomputed inputs: the joints packed
once per geometry, ``C`` for the dual-quaternion methods (``C_i = |a_i|^2 + |b_i|^2 - l_i^2``), ``l``
for ``newton_euler``, and the initial guess in the method's own unknowns; copying them into the work
buffer and the answer out of it is inside the timed region. Building ``C``
(6 subtractions), converting the guess, decoding the pose and the IK verification are outside the
timed region for every method alike. :func:`flops_per_iteration` counts the arithmetic of one update
(the limit beside the measured time).

References
----------
Zheng et al. (2023), Eqs. 32-36, 40, 46; Sec. 4.3-4.5.
"""

from __future__ import annotations

import math
import platform
import time
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from llvmlite import ir
from numba import njit, types
from numba.core import cgutils
from numba.extending import intrinsic
from numpy.typing import NDArray

from .compiled import WORK_SIZE, batch_inputs, solve_batch, solve_packed
from .kernels import _pack_joints
from .methods import COMPILED_METHODS, METHOD_CODES, REGISTRY

FloatArray = NDArray[np.float64]

__all__ = [
    "FLOPS_PER_ITERATION",
    "flops_per_iteration",
    "read_ticks",
    "tick_frequency_hz",
    "timer_overhead_ticks",
    "spin_kernel",
    "time_spin",
    "time_solves",
    "run_method",
    "warm_up",
]

_X86 = platform.machine().lower() in ("x86_64", "amd64", "i386", "i686")


# ---------------------------------------------------------------------------------------------
# the timer
# ---------------------------------------------------------------------------------------------
@intrinsic
def _readcyclecounter(typingctx):  # type: ignore[no-untyped-def]
    sig = types.int64()

    def codegen(context, builder, signature, args):  # type: ignore[no-untyped-def]
        if _X86:  # keep the counter read from drifting across the timed instructions
            fence = cgutils.get_or_insert_function(
                builder.module, ir.FunctionType(ir.VoidType(), []), "llvm.x86.sse2.lfence"
            )
            builder.call(fence, [])
        fn = cgutils.get_or_insert_function(
            builder.module, ir.FunctionType(ir.IntType(64), []), "llvm.readcyclecounter"
        )
        out = builder.call(fn, [])
        if _X86:
            builder.call(fence, [])
        return out

    return sig, codegen


@njit(cache=True, error_model="numpy")
def read_ticks() -> int:
    """The CPU time-stamp counter (ticks; see :func:`tick_frequency_hz`)."""
    return _readcyclecounter()


def tick_frequency_hz(duration_s: float = 0.05, rounds: int = 3) -> float:
    """Ticks per second of :func:`read_ticks`, calibrated against ``time.perf_counter_ns``.

    Parameters
    ----------
    duration_s : float
        Length of each calibration interval (busy wait), seconds.
    rounds : int
        Number of intervals; the median is returned.

    Returns
    -------
    float

    Raises
    ------
    RuntimeError
        If the counter does not advance (a platform without a readable cycle counter).
    """
    read_ticks()  # compile / load before measuring
    est = []
    for _ in range(rounds):
        t0, c0 = time.perf_counter_ns(), read_ticks()
        while time.perf_counter_ns() - t0 < duration_s * 1e9:
            pass
        c1, t1 = read_ticks(), time.perf_counter_ns()
        est.append((c1 - c0) / ((t1 - t0) * 1e-9))
    f = float(np.median(est))
    if not (f > 1e6 and math.isfinite(f)):
        raise RuntimeError(f"the cycle counter does not advance (estimated {f:g} Hz); cannot time the FK methods")
    return f


@njit(cache=True, error_model="numpy")
def timer_overhead_ticks(n: int) -> float:
    """Median ticks of an empty timed region (two counter reads), over ``n`` trials."""
    t = np.empty(n)
    for i in range(n):
        t0 = read_ticks()
        t1 = read_ticks()
        t[i] = t1 - t0
    return np.median(t)


@njit(cache=True, error_model="numpy")
def time_solves(method, Q, Cs, a, b, L, X0, f_tol, max_iter, x_max, warmup, repeats, out, iters, status, res, ticks):
    """Solve every pose and time it: ``warmup`` untimed solves, then ``repeats`` timed ones; median ticks.

    Parameters
    ----------
    method : int
        Code of :data:`METHOD_CODES`.
    Q : ndarray (8, 8, 8)
        Not read (the kernels use the leg vectors); kept so every consumer passes :func:`batch_inputs`' tuple.
    Cs : ndarray (n, 8)
        ``C`` of each pose (dual-quaternion methods).
    a, b : ndarray (6, 3)
        Joints, mm (packed once, every method).
    L : ndarray (n, 6)
        Leg lengths, mm (``newton_euler``).
    X0 : ndarray (n, m)
        Initial guesses in the solver's unknowns (``m = 8`` or ``6``).
    out : ndarray (n, m)
        Returned iterates (written).
    iters, status : int64 arrays (n,); res, ticks : float64 arrays (n,)
        Updates, status code, ``max|f|`` at the returned iterate, median ticks per solve (written).
    """
    n = X0.shape[0]
    work = np.empty(WORK_SIZE)
    _pack_joints(a, b, work)  # once per geometry, as every batch consumer does
    tk = np.empty(max(repeats, 1))
    for p in range(n):
        c, lp, x0, xo = Cs[p], L[p], X0[p], out[p]
        for _ in range(warmup):
            solve_packed(method, c, lp, x0, f_tol, max_iter, x_max, 1, 1e-12, xo, work)
        it, st, r = 0, 0, 0.0
        for q in range(repeats):
            t0 = read_ticks()
            it, st, r = solve_packed(method, c, lp, x0, f_tol, max_iter, x_max, 1, 1e-12, xo, work)
            t1 = read_ticks()
            tk[q] = t1 - t0
        iters[p] = it
        status[p] = st
        res[p] = r
        ticks[p] = np.median(tk[:repeats])


# ---------------------------------------------------------------------------------------------
# a function of known cost, for checking the timer
# ---------------------------------------------------------------------------------------------
@njit(cache=True, error_model="numpy")
def spin_kernel(n, seed):
    """A dependent chain of ``n`` floating-point multiply-adds (a cost that grows linearly with ``n``)."""
    x = seed
    for _ in range(n):
        x = x * 0.9999999 + 1e-7
    return x


@njit(cache=True, error_model="numpy")
def time_spin(n, repeats, sink):
    """Median ticks of ``repeats`` timed calls of :func:`spin_kernel` ``(n)``; results summed into ``sink[0]``."""
    tk = np.empty(repeats)
    for q in range(repeats):
        t0 = read_ticks()
        sink[0] += spin_kernel(n, sink[0])
        t1 = read_ticks()
        tk[q] = t1 - t0
    return np.median(tk)


# ---------------------------------------------------------------------------------------------
# operation counts of one update (the arithmetic limit beside the measured time)
# ---------------------------------------------------------------------------------------------
#: Flops of :func:`isolator.fk.kernels._solve6` on its Schur route (adjugates, the Hadamard test, the
#: scaled Schur complement, two reciprocals, the two back-substitutions).
SOLVE6_FLOPS = 283

#: Flops of :func:`isolator.fk.kernels._dq_legs` over the six legs: without / with the gradients.
DQ_F_FLOPS = 243
DQ_F_GRAD_FLOPS = 435


def flops_per_iteration(method: str) -> dict[str, int]:
    """Floating-point operations of one update of the compiled driver, by part (``+ - * /`` and ``sqrt``
    count 1 each, a fused multiply-add 2).

    Counted from the code of :mod:`isolator.fk.kernels` and the driver for the six real legs (the two padding lanes
    the SIMD loops also compute are not counted); ``tests/fk/test_timer.py`` re-counts every total and
    the leg and solve parts by running the kernels' Python source on a counting float.

    Parameters
    ----------
    method : str
        One of :data:`COMPILED_METHODS`.

    Returns
    -------
    dict
        Parts and ``total``; ``broyden`` is counted for a rank-one update (a restart instead costs the
        gradients, the 8 x 8 Jacobian and its Gauss-Jordan inverse), ``broyden_paper`` for an update
        ``k >= 1`` (update 0 has no inverse update), and ``newton_euler`` counts its 6 sin/cos
        separately (``transcendentals``, not in ``total``).

    Raises
    ------
    ValueError
        Unknown ``method``.
    """
    n = 8
    if method == "newton_dq":
        parts = {
            "f_and_gradients_from_leg_vectors": DQ_F_GRAD_FLOPS,
            "rotated_rows_and_back_rotation": 592,  # q_r^* q_d, rho_0, sigma_0; per leg q_r^* w_i, q_r^* g_i
            "schur_solve_6x6": SOLVE6_FLOPS,
            "step": n,
        }
    elif method == "broyden":
        parts = {
            "f_from_leg_vectors": DQ_F_FLOPS,
            "H_times_f_and_step": n * 2 * n + n,
            "y_Hy_den_norms_skip_test": 244,
            "rank_one_update": 2 * n * 2 * n + 2 * n,
        }
    elif method == "broyden_paper":
        parts = {
            "s_and_dots": 9 * n,
            "sU_and_den": 4 + 3 * n,
            "sU_times_Ainv": n * 2 * n,
            "Ainv_rank_one": n * (1 + 2 * n),
            "x_update": n * (2 * n + 2),
            "f_for_eps_test_only": DQ_F_FLOPS,
        }
    elif method == "newton_euler":
        parts = {
            "rotation_legs_and_rows": 261,  # R (Eq. 17), R a_i, v_i, m_i = R a_i x v_i, f_i
            "schur_solve_6x6": SOLVE6_FLOPS,
            "inverse_euler_rates": 9,
            "step": 6,
        }
        return dict(parts, total=sum(parts.values()), transcendentals=6)
    else:
        raise ValueError(f"method must be one of {', '.join(COMPILED_METHODS)}; got {method!r}")
    return dict(parts, total=sum(parts.values()))


#: :func:`flops_per_iteration` of every compiled method (8 unknowns).
FLOPS_PER_ITERATION: Mapping[str, Mapping[str, int]] = {m: flops_per_iteration(m) for m in COMPILED_METHODS}


def run_method(
    method: str,
    Q: FloatArray,
    Cs: FloatArray,
    a: FloatArray,
    b: FloatArray,
    L: FloatArray,
    X0: FloatArray,
    f_tol: float,
    max_iter: int,
    x_max: float = 1e6,
    *,
    warmup: int = 1,
    repeats: int = 5,
    timed: bool = True,
    n_blocks: int = 0,
) -> dict[str, Any]:
    """Run the compiled driver of one method over many poses, timed (:func:`time_solves`) or in parallel (:func:`solve_batch`).

    Parameters
    ----------
    method : str
        One of :data:`COMPILED_METHODS`.
    Q, Cs, a, b, L
        From :func:`isolator.fk.compiled.batch_inputs`.
    X0 : ndarray (n, 8) or (n, 6)
        Initial guesses in the solver's unknowns (``(n, 6)`` Euler ``y`` for ``newton_euler``).
    f_tol, max_iter, x_max
        Termination condition (as :class:`isolator.fk.reference.TerminationCondition`).
    warmup, repeats : int
        Untimed and timed solves per pose (``timed=True``).
    timed : bool
        Time each pose (one thread) or solve all poses on all threads without timing.
    n_blocks : int
        Blocks of the parallel loop (default: 8 per thread).

    Returns
    -------
    dict
        ``x`` (n, m), ``iterations``, ``status`` (int codes of :mod:`isolator.fk.methods`),
        ``residual`` and, when timed, ``ticks`` (median per solve).

    Raises
    ------
    ValueError
        Unknown method, bad shapes, ``repeats < 1``.
    """
    if method not in METHOD_CODES:
        raise ValueError(f"method must be one of {', '.join(COMPILED_METHODS)}; got {method!r}")
    m = 6 if REGISTRY[method].unknowns == "euler" else 8
    X0 = np.ascontiguousarray(X0, dtype=float)
    if X0.ndim != 2 or X0.shape[1] != m:
        raise ValueError(f"X0 must have shape (n, {m}) for {method}; got {X0.shape}")
    n = X0.shape[0]
    if Cs.shape != (n, 8) or L.shape != (n, 6):
        raise ValueError(f"Cs and L must have shapes ({n}, 8) and ({n}, 6); got {Cs.shape}, {L.shape}")
    if timed and (isinstance(repeats, bool) or int(repeats) < 1):
        raise ValueError(f"repeats must be a positive integer; got {repeats!r}")
    out = np.zeros((n, m))
    iters = np.zeros(n, dtype=np.int64)
    status = np.zeros(n, dtype=np.int64)
    res = np.zeros(n)
    args = (METHOD_CODES[method], Q, Cs, a, b, L, X0, float(f_tol), int(max_iter), float(x_max))
    result: dict[str, Any] = {}
    if timed:
        ticks = np.zeros(n)
        time_solves(*args, int(warmup), int(repeats), out, iters, status, res, ticks)
        result["ticks"] = ticks
    else:
        import numba

        nb = int(n_blocks) if n_blocks else 8 * numba.get_num_threads()
        solve_batch(*args, max(1, min(nb, n)), out, iters, status, res)
    result.update(x=out, iterations=iters, status=status, residual=res)
    return result


def warm_up(methods: Sequence[str] = COMPILED_METHODS, parallel: bool = False) -> None:
    """Compile (or load from cache) the timed and, optionally, the parallel kernels on a tiny problem."""
    from ..geometry import load_geometry
    from ..model.quadratic import quadratic_system
    from .reference import paper_initial_guess

    g = load_geometry("paper_table")
    Q, C = quadratic_system(g, np.full(6, 160.0))
    Qc, Cs, a, b, L = batch_inputs(Q, g.a, g.b, np.full((1, 6), 160.0))
    x0 = paper_initial_guess()[None, :]
    y0 = np.array([[9.0, 4.0, 90.0, 0.2, 0.3, -0.2]])
    for mth in methods:
        X0 = y0 if REGISTRY[mth].unknowns == "euler" else x0
        run_method(mth, Qc, Cs, a, b, L, X0, 1e-4, 5, warmup=1, repeats=1)
        if parallel:
            run_method(mth, Qc, Cs, a, b, L, X0, 1e-4, 5, timed=False)
