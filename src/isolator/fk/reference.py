r"""Forward kinematics, the readable NumPy reference: the specification of every method.

Like ``scipy.optimize._nonlin``: a :class:`TerminationCondition` with explicit tolerances, one
driver (:func:`drive`) that owns the loop, the termination tests and the guards, and one small
class per variant that implements **only its update rule** (:class:`NewtonDQ`, :class:`NewtonEuler`,
:class:`BroydenPaper`, :class:`Broyden`); :func:`scipy_root` is the MINPACK baseline. Every run
returns an :class:`FKResult`. The methods, their unknowns and claims are listed once, in
:mod:`isolator.fk.methods`; the compiled driver (:mod:`isolator.fk.compiled`) runs the same update
rules with the same termination tests and is checked against this module iterate by iterate.

Iterations are counted as **updates**: ``iterations = k`` means the returned iterate is ``x_k``
(``x_0`` is the initial guess, 0 updates). Conventions (the order of ``x``, ``q_d = P q_r / 2``,
Euler angles by Eq. 17, mm) are in ``docs/equations.md``.

References
----------
Zheng et al. (2023), Eqs. 17, 20, 24, 32-40, 46; Sec. 4.3-4.5.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable
from typing import Any

import numpy as np
import scipy.linalg as sla
from numpy.typing import ArrayLike, NDArray

from ..checks import check_array, check_choice, check_keys
from ..geometry import Geometry, load_geometry
from ..model.quadratic import jacobian, quadratic_system, residual
from ..quaternion import dual_quaternion_from_pose, euler_from_rotation, pose_from_dual_quaternion, rotation_from_euler
from . import methods as M
from .euler import GIMBAL_LOCK_COS, euler_leg_jacobian, euler_leg_residual
from .result import FKResult, Problem, TerminationCondition, finish, pose_errors

FloatArray = NDArray[np.float64]

__all__ = [
    "PAPER_INITIAL_P",
    "PAPER_INITIAL_EULER_DEG",
    "TerminationCondition",
    "FKResult",
    "paper_initial_guess",
    "pose_errors",
    "drive",
    "Update",
    "NewtonDQ",
    "NewtonEuler",
    "BroydenPaper",
    "Broyden",
    "scipy_root",
    "fk_all_modes",
    "forward_kinematics",
]

# Sec. 4.3: initial posture of the forward-kinematics run.
PAPER_INITIAL_P = (9.0, 4.0, 90.0)
PAPER_INITIAL_EULER_DEG = (11.5, 17.0, -11.5)


def paper_initial_guess(P: ArrayLike = PAPER_INITIAL_P, euler_deg: ArrayLike = PAPER_INITIAL_EULER_DEG) -> FloatArray:
    """Initial guess of Sec. 4.3 as a dual quaternion ``(q_r, q_d)``, Euler angles by Eq. 17.

    ``P0 = (9, 4, 90)`` mm, Euler ``(11.5, 17, -11.5)`` deg by Eq. 17. The paper prints a different
    ``q_d0`` (claim K9).
    """
    return dual_quaternion_from_pose(
        np.asarray(P, dtype=float), rotation_from_euler(np.asarray(euler_deg, dtype=float), degrees=True)
    )


# ---------------------------------------------------------------------------------------------
# the driver and the update rules
# ---------------------------------------------------------------------------------------------
def _ops() -> dict[str, int]:
    return {
        "matrix_inversions": 0,
        "linear_solves": 0,
        "f_evaluations": 0,
        "f_evaluations_used_by_update": 0,
        "jacobian_evaluations": 0,
    }


class Update:
    """One variant's update rule. ``ops`` is the counter the driver points at setup/loop."""

    ops: dict[str, int]

    def start(self, x: FloatArray, f: FloatArray) -> None:  # after f(x_0), before the loop
        return None

    def step(self, k: int, x: FloatArray, f: FloatArray) -> FloatArray:  # x_{k+1}
        raise NotImplementedError

    def accept(self, x: FloatArray, f: FloatArray, xn: FloatArray, fn: FloatArray) -> None:
        return None


def _solve(A: FloatArray, b: FloatArray) -> FloatArray:
    """LU solve (LAPACK getrf/getrs of scipy); raises LinAlgError if singular."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", sla.LinAlgWarning)  # ill-conditioning is handled by the guards
        return sla.solve(A, b, check_finite=False)


def _inv(A: FloatArray) -> FloatArray:
    """Explicit inverse (LAPACK getrf/getri of scipy); raises LinAlgError if singular."""
    return sla.inv(A, check_finite=False)


def _max_abs(v: FloatArray) -> float:
    return float(np.max(np.abs(v)))


def drive(
    update: Update, fun: Callable[[FloatArray], FloatArray], x0: FloatArray, cond: TerminationCondition
) -> tuple[FloatArray, int, list[float], list[FloatArray], int, dict[str, dict[str, int]]]:
    """Run an update rule to termination: the loop, the residual test and the guards of every method.

    Before every update the residual test ``max|f(x_k)| <= f_tol``; after it the guards (a NaN/inf
    step or residual, ``max|x_{k+1}| > x_max``, a singular matrix) end the run at ``x_k``. The
    compiled driver (:mod:`isolator.fk.compiled`) has the same control flow.

    Returns ``(x, iterations, history, iterates, status, ops)``; ``x`` is always finite and
    ``status`` a code of :mod:`isolator.fk.methods`.
    """
    ops = {"setup": _ops(), "loop": _ops()}
    update.ops = ops["setup"]
    x = np.array(x0, dtype=float)
    f = fun(x)
    ops["setup"]["f_evaluations"] += 1
    hist, its = [_max_abs(f)], [x.copy()]
    if not np.all(np.isfinite(f)):
        return x, 0, hist, its, M.STATUS_NONFINITE, ops
    try:
        update.start(x, f)
    except np.linalg.LinAlgError:
        return x, 0, hist, its, M.STATUS_SINGULAR, ops
    update.ops = ops["loop"]
    for k in range(cond.max_iter):
        if hist[k] <= cond.f_tol:
            return x, k, hist, its, M.STATUS_CONVERGED, ops
        try:
            xn = update.step(k, x, f)
        except np.linalg.LinAlgError:
            return x, k, hist, its, M.STATUS_SINGULAR, ops
        if not np.all(np.isfinite(xn)):
            return x, k, hist, its, M.STATUS_NONFINITE, ops
        if _max_abs(xn) > cond.x_max:
            return x, k, hist, its, M.STATUS_DIVERGED, ops
        fn = fun(xn)
        ops["loop"]["f_evaluations"] += 1
        if not np.all(np.isfinite(fn)):
            return x, k, hist, its, M.STATUS_NONFINITE, ops
        try:
            update.accept(x, f, xn, fn)
        except np.linalg.LinAlgError:
            return x, k, hist, its, M.STATUS_SINGULAR, ops
        x, f = xn, fn
        hist.append(_max_abs(f))
        its.append(x.copy())
    status = M.STATUS_CONVERGED if hist[-1] <= cond.f_tol else M.STATUS_MAX_ITER
    return x, cond.max_iter, hist, its, status, ops


class _Newton(Update):
    r"""Newton-Raphson: :math:`x_{k+1} = x_k - J(x_k)^{-1} f(x_k)`, one LU solve per step (no explicit inverse)."""

    def __init__(self, jac: Callable[[FloatArray], FloatArray]) -> None:
        self.jac = jac

    def step(self, k: int, x: FloatArray, f: FloatArray) -> FloatArray:
        J = self.jac(x)
        self.ops["jacobian_evaluations"] += 1
        self.ops["linear_solves"] += 1
        self.ops["f_evaluations_used_by_update"] += 1
        return x - _solve(J, f)


class NewtonDQ(_Newton):
    r"""Newton-Raphson on the eight quadratic equations (Eq. 33), with ``J`` of Eq. 35.

    .. math:: x_{k+1} = x_k - J_x^q(x_k)^{-1} f(x_k), \quad J_x^q = x^T Q

    Each step evaluates ``J`` and solves one 8 x 8 system by LU (no explicit inverse).
    References: Zheng et al. (2023), Eqs. 32, 33, 35.
    """

    def __init__(self, Q: FloatArray) -> None:
        super().__init__(lambda x: jacobian(Q, x))


class NewtonEuler(_Newton):
    r"""Newton-Raphson on the rotation-matrix model (Sec. 4.4, Fig. 10), ``y = (P, alpha, beta, gamma)``.

    .. math:: y_{k+1} = y_k - J_E(y_k)^{-1} f_E(y_k), \quad f_{E,i} = |P + R(\alpha,\beta,\gamma) a_i - b_i|^2 - l_i^2

    6 x 6, ``R`` by Eq. 17, residuals of Eq. 46 (:mod:`isolator.fk.euler`).
    """

    def __init__(self, geometry: Geometry) -> None:
        super().__init__(lambda y: euler_leg_jacobian(geometry, y))

    def step(self, k: int, x: FloatArray, f: FloatArray) -> FloatArray:
        if abs(math.cos(x[4])) <= GIMBAL_LOCK_COS:  # Euler rates undefined (isolator.fk.euler)
            raise np.linalg.LinAlgError("gimbal lock")
        return super().step(k, x, f)


class BroydenPaper(Update):
    r"""The enhanced Broyden iteration exactly as Eq. 40 prints it.

    Notes
    -----
    .. math::
        A_0^{-1} &= J(x_0)^{-1}, \qquad x_1 = \tfrac12 x_0 - A_0^{-1} C,\\
        U^{-1} &= -\frac{1}{2 s_k^T s_k}\Big(E + \frac{x_k s_k^T}{s_k^T (x_k - 2 x_{k-1})}\Big),\\
        A_k^{-1} &= A_{k-1}^{-1} - \frac{s_k s_k^T U^{-1} A_{k-1}^{-1}}{1 + s_k^T U^{-1} s_k},\qquad
        x_{k+1} = \tfrac12 x_k - A_k^{-1} C \quad (k \ge 1),

    with :math:`s_k = x_k - x_{k-1}`. Eq. 40 starts at ``k = 1`` and needs ``x_1``; we take the same
    update with ``A_0`` (the natural reading). Because ``f(x) = J(x) x / 2 + C`` exactly (Eq. 36),
    ``x_0/2 - J(x_0)^{-1} C = x_0 - J(x_0)^{-1} f(x_0)``: ``x_1`` is exactly a Newton step. For a
    general ``A_k`` the line ``x_{k+1} = x_k/2 - A_k^{-1} C`` equals the quasi-Newton step
    ``x_k - A_k^{-1} f(x_k)`` only if ``A_k x_k = J(x_k) x_k``. ``f`` is evaluated by the driver
    only for the convergence test: the update uses ``C`` and the iterates, never ``f`` or ``Q``
    after ``A_0``.

    References
    ----------
    Zheng et al. (2023), Eqs. 36-40.
    """

    def __init__(self, Q: FloatArray, C: FloatArray) -> None:
        self.Q, self.C = Q, C

    def start(self, x: FloatArray, f: FloatArray) -> None:
        self.Ainv = _inv(jacobian(self.Q, x))
        self.ops["jacobian_evaluations"] += 1
        self.ops["matrix_inversions"] += 1
        self.xprev = x.copy()

    def step(self, k: int, x: FloatArray, f: FloatArray) -> FloatArray:
        if k >= 1:
            s = x - self.xprev
            n = s.size
            Uinv = -(np.eye(n) + np.outer(x, s) / (s @ (x - 2.0 * self.xprev))) / (2.0 * (s @ s))
            sU = s @ Uinv
            self.Ainv = self.Ainv - np.outer(s, sU) @ self.Ainv / (1.0 + sU @ s)
            if not np.all(np.isfinite(self.Ainv)):
                return np.full_like(x, np.nan)
        self.xprev = x
        return 0.5 * x - self.Ainv @ self.C


class Broyden(Update):
    r"""Ours, not the paper's: Broyden's good method on the inverse Jacobian, with a skip rule and restarts.

    Notes
    -----
    .. math::
        H_0 = J(x_0)^{-1},\quad x_{k+1} = x_k - H_k f(x_k),\quad
        H_{k+1} = H_k + \frac{(s_k - H_k y_k)\, s_k^T H_k}{s_k^T H_k y_k}

    (Sherman-Morrison inverse of Broyden's rank-one update of Eq. 34, the update Eq. 38 starts
    from), ``s_k = x_{k+1} - x_k``, ``y_k = f(x_{k+1}) - f(x_k)``. Safeguards, exactly:

    * **restart**: if ``max|f(x_{k+1})| >= max|f(x_k)|`` for ``restart_after`` consecutive steps
      (default 1: every step that fails to reduce the residual), ``H_{k+1} = J(x_{k+1})^{-1}`` (fresh
      inversion) instead of the rank-one update, and the counter is reset. With
      ``restart_after = 3`` the run from the paper's initial guess fails to converge in 100 steps
      (the Newton path itself is non-monotone there), hence the default 1.
    * **skip**: the update is skipped (``H_{k+1} = H_k``) when
      ``|s^T H y| <= skip_tol |s| |H y|`` (default ``skip_tol = 1e-12``).
    """

    def __init__(self, Q: FloatArray, restart_after: int = 1, skip_tol: float = 1e-12) -> None:
        self.Q, self.restart_after, self.skip_tol = Q, restart_after, skip_tol
        self.restarts = 0
        self.skipped = 0

    def start(self, x: FloatArray, f: FloatArray) -> None:
        self.H = _inv(jacobian(self.Q, x))
        self.ops["jacobian_evaluations"] += 1
        self.ops["matrix_inversions"] += 1
        self.bad = 0

    def step(self, k: int, x: FloatArray, f: FloatArray) -> FloatArray:
        self.ops["f_evaluations_used_by_update"] += 1
        self.dx = -(self.H @ f)
        return x + self.dx

    def accept(self, x: FloatArray, f: FloatArray, xn: FloatArray, fn: FloatArray) -> None:
        self.bad = 0 if _max_abs(fn) < _max_abs(f) else self.bad + 1
        if self.bad >= self.restart_after:
            self.H = _inv(jacobian(self.Q, xn))
            self.ops["jacobian_evaluations"] += 1
            self.ops["matrix_inversions"] += 1
            self.bad = 0
            self.restarts += 1
            return
        dx = self.dx
        Hy = self.H @ (fn - f)
        den = dx @ Hy
        if abs(den) > self.skip_tol * np.sqrt(dx @ dx) * np.sqrt(Hy @ Hy):
            self.H = self.H + np.outer(dx - Hy, dx @ self.H) / den
        else:
            self.skipped += 1


_NUMBA_OPS = {"backend": "numba: operation counts are recorded by the numpy backend"}


def _run_dq(pb: Problem, backend: str, restart_after: int, skip_tol: float, trace: bool = True) -> FKResult:
    """``newton_dq``, ``broyden_paper`` or ``broyden`` (Eqs. 32-40) on one backend."""
    x0, cond = pb.x0, pb.cond
    if backend == "numba":
        from .compiled import solve_traced

        n_it, status, its, hist = solve_traced(
            pb.method, pb.Q, pb.C, pb.g.a, pb.g.b, pb.lengths, x0, cond.f_tol, cond.max_iter, cond.x_max,
            restart_after, skip_tol,
        )  # fmt: skip
        return finish(pb, its, its, hist, n_it, status, dict(_NUMBA_OPS), backend)
    upd: Update
    if pb.method == "newton_dq":
        upd = NewtonDQ(pb.Q)
    elif pb.method == "broyden_paper":
        upd = BroydenPaper(pb.Q, pb.C)
    else:
        upd = Broyden(pb.Q, restart_after, skip_tol)
    x, n_it, hist_l, its_l, status, ops = drive(upd, lambda z: residual(pb.Q, pb.C, z), x0, cond)
    if isinstance(upd, Broyden):
        ops.update(restarts=upd.restarts, skipped_updates=upd.skipped)
    arr = np.asarray(its_l)
    return finish(pb, arr, arr, np.asarray(hist_l), n_it, status, ops, backend, trace=trace)


def _run_euler(pb: Problem, backend: str, trace: bool = True) -> FKResult:
    """``newton_euler`` (Sec. 4.4): ``x0`` converted to ``y_0`` by Eqs. 20, 21 and the inverse of Eq. 17."""
    g, cond = pb.g, pb.cond
    P0, R0 = pose_from_dual_quaternion(pb.x0)
    y0 = np.concatenate([P0, euler_from_rotation(R0)])
    if backend == "numba":
        from .compiled import solve_traced

        n_it, status, its, hist = solve_traced(
            "newton_euler", pb.Q, pb.C, g.a, g.b, pb.lengths, y0, cond.f_tol, cond.max_iter, cond.x_max,
        )  # fmt: skip
        ops: dict[str, Any] = dict(_NUMBA_OPS)
    else:
        _, n_it, hist_l, its_l, status, ops = drive(
            NewtonEuler(g), lambda y: euler_leg_residual(g, pb.lengths, y), y0, cond
        )
        hist, its = np.asarray(hist_l), np.asarray(its_l)
    its = its[: n_it + 1] if trace else its[n_it : n_it + 1]
    hist = hist if trace else hist[n_it : n_it + 1]
    dq = np.array([dual_quaternion_from_pose(y[:3], rotation_from_euler(y[3:])) for y in its])
    y = its[-1]
    pose = (np.array(y[:3]), rotation_from_euler(y[3:]))
    return finish(pb, dq, its, hist, n_it, status, ops, backend, pose=pose, trace=trace)


def scipy_root(pb: Problem, method: str = "hybr") -> FKResult:
    r"""Baseline: ``scipy.optimize.root`` on the eight equations of Eq. 32 with the Jacobian of Eq. 35.

    ``method`` ``"hybr"`` (MINPACK hybrd, Powell hybrid) or ``"lm"`` (lmder, Levenberg-Marquardt); the
    result's ``method`` is ``scipy_hybr`` / ``scipy_lm``. ``max_iter`` is not passed to scipy (its own
    defaults apply: ``maxfev = 200 (n + 1)`` for ``hybr``, ``100 (n + 1)`` for ``lm``); ``f_tol`` and
    ``leg_tol`` decide ``converged`` on the returned point. ``iterations`` = scipy's ``nfev``;
    ``residual_history`` = ``max|f|`` at every point where scipy evaluated ``f`` (``x_0`` first),
    ``iterates`` those points. Called by :func:`forward_kinematics` (``method="scipy_hybr"`` etc.).

    References
    ----------
    Zheng et al. (2023), Eqs. 32, 35.
    """
    from scipy.optimize import root

    Q, C, x0, cond = pb.Q, pb.C, pb.x0, pb.cond
    pts: list[FloatArray] = []
    ops = {"setup": _ops(), "loop": _ops()}
    ops["loop"].update(matrix_inversions="n/a (MINPACK QR)", linear_solves="n/a (MINPACK QR)")

    def fun(z: FloatArray) -> FloatArray:
        pts.append(np.array(z, dtype=float))
        ops["loop"]["f_evaluations"] += 1
        return residual(Q, C, z)

    def jac(z: FloatArray) -> FloatArray:
        ops["loop"]["jacobian_evaluations"] += 1
        return jacobian(Q, z)

    try:
        with np.errstate(all="ignore"):
            sol = root(fun, x0, jac=jac, method=method)
        xs, msg, success = np.asarray(sol.x, dtype=float), str(sol.message).strip(), bool(sol.success)
    except (ValueError, np.linalg.LinAlgError) as exc:  # pragma: no cover - defensive
        xs, msg, success = x0.copy(), f"scipy raised {type(exc).__name__}: {exc}", False
    pts = [x0.copy()] + [p for p in pts if np.all(np.isfinite(p))]
    if len(pts) > 1 and np.array_equal(pts[1], x0):
        del pts[1]  # scipy's first evaluation is at x0
    if np.all(np.isfinite(xs)) and not np.array_equal(pts[-1], xs):
        pts.append(xs)
    its = np.asarray(pts)
    with np.errstate(all="ignore"):
        hist = np.max(np.abs(residual(Q, C, its)), axis=1)
    fx = float(hist[-1])
    ok = np.isfinite(fx) and fx <= cond.f_tol
    note = f"scipy root(method={method!r}) success={success}: {' '.join(msg.split())}; max|f| at the returned point {fx:.3g}"
    note += " (residual test passed)" if ok else f" > f_tol={cond.f_tol:g} (residual test failed)"
    status = "converged" if ok else "scipy_stopped"
    return finish(pb, its, its, hist, len(its) - 1, status, ops, "scipy", note=note)


def fk_all_modes(pb: Problem, **options: Any) -> FKResult:
    """``method="all_modes"``: every assembly mode by homotopy continuation, then the real mode nearest ``x0``.

    The update rule of this non-iterative method is :func:`isolator.fk.homotopy.fk_all_modes` (imported on
    first use: numba is not loaded by this module). References: Zheng et al. (2023), Eqs. 32, 46.
    """
    from .homotopy import fk_all_modes as _all_modes

    return _all_modes(pb, **options)


# ---------------------------------------------------------------------------------------------
# the public entry point
# ---------------------------------------------------------------------------------------------
_PAPER_X0: list[FloatArray] = []  # paper_initial_guess(), computed once
_RUN_LEAN: list[Callable[..., FKResult]] = []  # isolator.fk.lean.run_lean, imported on first use (numba)


def _check_lengths(lengths: ArrayLike) -> tuple[FloatArray, float | None]:
    """``check_array(lengths, "lengths", (6,), positive=True, unit="mm")`` and ``sum(lengths)`` (``None`` off the fast
    path), with a fast path for a float64 (6,) array."""
    if type(lengths) is np.ndarray and lengths.dtype == np.float64 and lengths.shape == (6,):
        t = lengths.tolist()
        total = sum(t)
        if total < math.inf and min(t) > 0.0:  # NaN: the sum is NaN and fails; inf: the sum is inf or NaN
            return lengths, total
    return check_array(lengths, "lengths", (6,), positive=True, unit="mm"), None


def _check_x0(x0: ArrayLike | None) -> FloatArray:
    """``x0`` validated (finite, shape (8,), ``q_r != 0``); ``None``: the paper's guess (one shared array: the lean
    path only reads it, every other path copies it)."""
    if x0 is None:
        if not _PAPER_X0:
            _PAPER_X0.append(paper_initial_guess())
        return _PAPER_X0[0]
    if type(x0) is np.ndarray and x0.dtype == np.float64 and x0.shape == (8,):
        t = x0.tolist()
        if -math.inf < sum(t) < math.inf and (t[0] or t[1] or t[2] or t[3]):  # a finite sum: every entry finite
            return x0
    arr = check_array(x0, "x0 (q_r1, q_r2, q_r3, q_r0, q_d1, q_d2, q_d3, q_d0)", (8,))
    if not np.any(arr[:4]):
        raise ValueError("x0 must have a nonzero real part q_r")
    return arr


#: TerminationCondition by (type, value) of (tol, max_iter, leg_tol): a controller passes the same ones every call
_CONDITIONS: dict[tuple[Any, ...], TerminationCondition] = {}


def termination(tol: float, max_iter: int, leg_tol: float) -> TerminationCondition:
    """The :class:`TerminationCondition` of the public arguments (``tol`` is ``f_tol``); a one-line error names them.

    Validated once per distinct ``(type, value)`` triple (cached; a NaN never matches, so it is checked each time).
    """
    key = (type(tol), tol, type(max_iter), max_iter, type(leg_tol), leg_tol)
    try:
        return _CONDITIONS[key]
    except (KeyError, TypeError):  # TypeError: an unhashable argument (rejected below)
        pass
    try:
        cond = TerminationCondition(f_tol=tol, max_iter=max_iter, leg_tol=leg_tol)
    except ValueError as exc:
        msg = str(exc).replace("f_tol", "tol", 1) if str(exc).startswith("f_tol") else str(exc)
        raise ValueError(msg) from None
    if len(_CONDITIONS) < 256 and all(type(v) in (int, float) for v in (tol, max_iter, leg_tol)):
        _CONDITIONS[key] = cond
    return cond


def _broyden_options(options: dict[str, Any]) -> tuple[int, float]:
    restart_after = options.get("restart_after", 1)
    skip_tol = options.get("skip_tol", 1e-12)
    if isinstance(restart_after, bool) or not isinstance(restart_after, (int, np.integer)) or restart_after < 1:
        raise ValueError(f"restart_after must be a positive integer; got {restart_after!r}")
    if (
        isinstance(skip_tol, bool)
        or not isinstance(skip_tol, (int, float))
        or not (math.isfinite(skip_tol) and skip_tol >= 0)
    ):
        raise ValueError(f"skip_tol must be finite and >= 0; got {skip_tol!r}")
    return int(restart_after), float(skip_tol)


def forward_kinematics(
    geometry: Geometry | str,
    lengths: ArrayLike,
    x0: ArrayLike | None = None,
    method: str = "newton_dq",
    tol: float = 1e-4,
    max_iter: int = 100,
    *,
    leg_tol: float = 1e-2,
    backend: str = "numpy",
    trace: bool = False,
    **options: Any,
) -> FKResult:
    r"""Platform pose from six leg lengths (forward kinematics, Sec. 3.4, Eqs. 32-40).

    Parameters
    ----------
    geometry : Geometry or str
        Joints ``a_i`` (platform frame), ``b_i`` (base frame), mm; a name is loaded once by
        :func:`isolator.geometry.load_geometry`.
    lengths : array_like, shape (6,)
        Leg lengths, mm; finite and positive.
    x0 : array_like, shape (8,), optional
        Initial dual quaternion ``(q_r1, q_r2, q_r3, q_r0, q_d1, q_d2, q_d3, q_d0)`` (vector parts
        first, ``q_d = P q_r / 2``). ``None``: the paper's initial guess of Sec. 4.3,
        ``P0 = (9, 4, 90)`` mm, Euler ``(11.5, 17, -11.5)`` deg (Eq. 17).
    method : str
        One of :data:`isolator.fk.methods.METHODS`.
    tol : float
        ``f_tol`` of the residual test ``max |f_i| <= tol`` (the paper's eps).
    max_iter : int
        Maximum number of updates.
    leg_tol : float
        IK verification tolerance, mm (see :class:`TerminationCondition`).
    backend : {"numpy", "numba"}
        For the methods of :data:`isolator.fk.methods.COMPILED_METHODS`: this reference or the
        compiled driver (:mod:`isolator.fk.compiled`, the same update rules to rounding). Ignored by
        ``scipy_*``.
    **options
        Options of the method (:attr:`isolator.fk.methods.Method.options`): for ``broyden``,
        ``restart_after`` (int, default 1) and ``skip_tol`` (float, default 1e-12), see :class:`Broyden`;
        for ``all_modes`` (every assembly mode by homotopy continuation, then the real mode nearest
        ``x0``: :func:`isolator.fk.homotopy.fk_all_modes`), ``seed`` and ``cache_dir`` of the start system.
    trace : bool
        ``False`` (default, the lean call a controller makes): the result's ``residual_history``,
        ``iterates``, ``native_iterates`` and ``dq_residual_history`` hold only the returned iterate, and
        with ``backend="numba"`` no trace is recorded at all. ``True``: every iterate (Figs. 9-11).
        Verification (IK check, certificate) is the same either way. ``scipy_*`` and ``all_modes`` always
        record every point.

    Returns
    -------
    FKResult

    Raises
    ------
    ValueError
        Bad ``lengths``, ``x0``, ``method``, ``tol``, ``max_iter``, ``leg_tol``, ``backend`` or an
        unknown option; one line naming it, before any work.

    References
    ----------
    Zheng et al. (2023), Sec. 3.4, Sec. 4.3-4.4, Eqs. 32-40, 46.
    """
    info = M.REGISTRY.get(method) if type(method) is str else None
    if info is None:
        info = M.method_info(method)  # raises: one line listing the methods
    if options:
        check_keys(options, info.options, f"forward_kinematics(method={method!r})")
    if not (type(backend) is str and backend in M.BACKENDS):
        check_choice(backend, "backend", M.BACKENDS)
    if trace is not False and trace is not True and not isinstance(trace, np.bool_):
        raise ValueError(f"trace must be True or False; got {trace!r}")
    lengths, length_sum = _check_lengths(lengths)
    x0 = _check_x0(x0)
    cond = termination(tol, max_iter, leg_tol)
    restart_after, skip_tol = _broyden_options(options) if options else (1, 1e-12)
    g = geometry if type(geometry) is Geometry else load_geometry(geometry)
    if backend == "numba" and not trace and info.code >= 0:  # the lean path builds (Q, C) itself
        if not _RUN_LEAN:
            from .lean import run_lean

            _RUN_LEAN.append(run_lean)
        return _RUN_LEAN[0](method, g, lengths, x0, cond, restart_after, skip_tol, length_sum)
    if _PAPER_X0 and x0 is _PAPER_X0[0]:
        x0 = x0.copy()
    Q, C = quadratic_system(g, lengths)
    pb = Problem(method, g, lengths, Q, C, x0, cond)
    if method == "all_modes":
        return fk_all_modes(pb, **options)
    if method.startswith("scipy_"):
        return scipy_root(pb, method.removeprefix("scipy_"))
    if info.unknowns == "euler":
        return _run_euler(pb, backend, bool(trace))
    return _run_dq(pb, backend, restart_after, skip_tol, bool(trace))
