r"""Forward-kinematics solvers of Sec. 3.4 and Sec. 4.3-4.4, behind one small interface.

Like ``scipy.optimize._nonlin``: a :class:`TerminationCondition` with explicit tolerances, one
driver (:func:`_drive`) that owns the loop, the termination tests and the guards, and one small
class per variant that implements **only its update rule**. Every run returns an :class:`FKResult`.

Variants (``method`` names)
---------------------------
``newton_euler``
    Newton-Raphson on the traditional rotation-matrix model of Sec. 4.4 / Fig. 10: unknowns
    ``y = (P_x, P_y, P_z, alpha, beta, gamma)`` (mm, rad), ``R`` by Eq. 17, residuals
    ``|P + R a_i - b_i|^2 - l_i^2`` (Eq. 46), analytic Jacobian (:func:`euler_leg_jacobian`).
``newton_dq``
    Newton-Raphson on the eight quadratic equations (Eqs. 32, 33), ``J`` of Eq. 35.
``broyden_paper``
    The "enhanced Broyden" iteration **exactly as Eq. 40 prints it** (see :class:`_BroydenPaper`).
``broyden``
    Ours, not the paper's: Broyden's good update of the inverse Jacobian by Sherman-Morrison with
    a skip rule and Jacobian restarts (see :class:`_Broyden`).
``scipy_hybr``, ``scipy_lm``
    ``scipy.optimize.root`` (MINPACK hybrd / lmder) on the same eight equations with ``jac``.

Conventions
-----------
Dual quaternions ``x = (q_r1, q_r2, q_r3, q_r0, q_d1, q_d2, q_d3, q_d0)``, vector parts first,
``q_d = P q_r / 2``; Euler angles by Eq. 17; millimetres. Iterations are counted as **updates**:
``iterations = k`` means the returned iterate is ``x_k`` (``x_0`` is the initial guess, 0 updates).

References
----------
Zheng et al. (2023), Eqs. 17, 20, 24, 32-40, 46; Sec. 4.3-4.5.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.linalg as sla
from numpy.typing import ArrayLike, NDArray

from . import kernels as _k
from .geometry import Geometry, load_geometry
from .kinematics import leg_lengths
from .model import jacobian, quadratic_system, residual
from .quaternion import (
    dual_quaternion_from_pose,
    euler_from_rotation,
    pose_from_dual_quaternion,
    rotation_from_euler,
)

FloatArray = NDArray[np.float64]

__all__ = [
    "METHODS",
    "KERNEL_METHODS",
    "PAPER_INITIAL_P",
    "PAPER_INITIAL_EULER_DEG",
    "TerminationCondition",
    "FKResult",
    "paper_initial_guess",
    "euler_rotation_derivatives",
    "euler_leg_residual",
    "euler_leg_jacobian",
    "newton_euler",
    "newton_dq",
    "broyden_paper",
    "broyden",
    "scipy_root",
    "forward_kinematics",
    "eq40_consistency",
    "pose_errors",
    "trace_table",
    "convergence_study",
    "TRACE_COLUMNS",
    "CONVERGENCE_COLUMNS",
]

METHODS = ("broyden_paper", "broyden", "newton_dq", "newton_euler", "scipy_hybr", "scipy_lm")
KERNEL_METHODS = ("broyden_paper", "broyden", "newton_dq", "newton_euler")
BACKENDS = ("numpy", "numba")

# Sec. 4.3: initial posture of the forward-kinematics run.
PAPER_INITIAL_P = (9.0, 4.0, 90.0)
PAPER_INITIAL_EULER_DEG = (11.5, 17.0, -11.5)

_STATUS_MESSAGES = {
    _k.STATUS_CONVERGED: "residual test passed: max|f| <= f_tol",
    _k.STATUS_MAX_ITER: "iteration limit reached without passing the residual test",
    _k.STATUS_DIVERGED: "diverged: an iterate left the bound |x_j| <= x_max",
    _k.STATUS_NONFINITE: "the step or the residual became NaN/inf",
    _k.STATUS_SINGULAR: "singular matrix: the linear solve/inversion failed",
}


@dataclass(frozen=True)
class TerminationCondition:
    r"""Explicit tolerances of every forward-kinematics run.

    Attributes
    ----------
    f_tol : float
        Residual test ``max_i |f_i(x_k)| <= f_tol`` (the paper's "esp", Sec. 4.3), in the units of
        the solver's own residuals (mm^2 for the leg equations).
    max_iter : int
        Maximum number of updates.
    leg_tol : float
        Final verification, mm: the returned pose must reproduce the input leg lengths by inverse
        kinematics (Eq. 46), ``max_i |l_i(P, R) - l_i| <= leg_tol``. Default 0.01 mm, derived from
        ``f_tol``: the decoded pose normalises ``q_r``, and with ``|q_r|^2 = 1 + f_7`` the leg
        equations give ``L_i^2 - l_i^2 = f_i - f_7 (L_i^2 - |a_i|^2 - |b_i|^2)`` (``f_8`` enters only
        squared), so the residual test at ``f_tol = 1e-4`` allows
        ``|L_i - l_i| <= f_tol (1 + max|C_i|) / (2 min l_i) = 9.5e-3 mm`` for the paper's case.
        A tighter ``leg_tol`` would reject iterates the paper's criterion accepts; any spurious or
        wrong pose is off by millimetres.
    x_max : float
        Divergence guard: a run stops when an iterate has a component with ``|x_j| > x_max``.
    """

    f_tol: float = 1e-4
    max_iter: int = 100
    leg_tol: float = 1e-2
    x_max: float = 1e6

    def __post_init__(self) -> None:
        for name in ("f_tol", "leg_tol", "x_max"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not (math.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be a positive finite number; got {v!r}")
        mi = self.max_iter
        if isinstance(mi, bool) or not isinstance(mi, (int, np.integer)) or mi < 1:
            raise ValueError(f"max_iter must be a positive integer; got {mi!r}")


@dataclass(frozen=True, eq=False)
class FKResult:
    """Outcome of one forward-kinematics run.

    Attributes
    ----------
    x : ndarray, shape (8,)
        Returned iterate as a dual quaternion ``(q_r1, q_r2, q_r3, q_r0, q_d1, q_d2, q_d3, q_d0)``.
    P : ndarray, shape (3,)
        Position decoded from ``x`` (Eqs. 20, 21), mm. Never NaN.
    R : ndarray, shape (3, 3)
        Rotation decoded from ``x``.
    converged : bool
        True only if the residual test passed **and** ``(P, R)`` reproduces the input lengths by
        inverse kinematics within ``leg_tol``. Otherwise ``P, R`` are the last finite iterate (or
        ``x_0``), **not a solution**; ``message`` says which.
    iterations : int
        Number of updates (the returned iterate is ``x_iterations``). For ``scipy_*``: the
        number of residual evaluations after ``x_0`` (``nfev``).
    residual_history : ndarray, shape (iterations + 1,)
        ``max |f_i|`` of the solver's own residuals at ``x_0 .. x_iterations``. For
        ``newton_euler`` these are the rotation-matrix model's residuals; see ``dq_residual_history``.
        For ``scipy_*``: at every point where scipy evaluated ``f``.
    message : str
    method : str
    leg_error : float
        ``max_i |l_i(P, R) - l_i|``, mm.
    status : str
        ``converged``, ``max_iter``, ``diverged``, ``nonfinite``, ``singular``, ``leg_check_failed``
        or ``scipy_stopped``.
    iterates : ndarray, shape (iterations + 1, 8)
        Every iterate as a dual quaternion.
    native_iterates : ndarray, shape (iterations + 1, n)
        Every iterate in the solver's own unknowns (``y`` for ``newton_euler``, else ``x``).
    dq_residual_history : ndarray, shape (iterations + 1,)
        ``max |f_i|`` of the dual-quaternion system (Eq. 32) at each (converted) iterate.
    operations : dict
        Operation counts of the run (NumPy backend): ``setup`` and ``loop`` mappings of
        ``matrix_inversions, linear_solves, f_evaluations, f_evaluations_used_by_update,
        jacobian_evaluations``; plus ``restarts``/``skipped_updates`` for ``broyden``.
    backend : str
    """

    x: FloatArray
    P: FloatArray
    R: FloatArray
    converged: bool
    iterations: int
    residual_history: FloatArray
    message: str
    method: str
    leg_error: float
    status: str = ""
    iterates: FloatArray = field(default_factory=lambda: np.empty((0, 8)))
    native_iterates: FloatArray = field(default_factory=lambda: np.empty((0, 8)))
    dq_residual_history: FloatArray = field(default_factory=lambda: np.empty(0))
    operations: dict[str, Any] = field(default_factory=dict)
    backend: str = "numpy"


# ---------------------------------------------------------------------------------------------
# the traditional rotation-matrix model (Sec. 4.4)
# ---------------------------------------------------------------------------------------------
def euler_rotation_derivatives(angles: ArrayLike) -> tuple[FloatArray, FloatArray]:
    r"""``R`` of Eq. 17 and its partial derivatives with respect to ``(alpha, beta, gamma)``.

    Parameters
    ----------
    angles : array_like, shape (3,)
        ``(alpha, beta, gamma)`` in radians.

    Returns
    -------
    R : ndarray, shape (3, 3)
    dR : ndarray, shape (3, 3, 3)
        ``dR[j] = dR / d angle_j``.

    Notes
    -----
    .. math:: R = R_z(\gamma) R_y(\beta) R_x(\alpha), \quad
        \partial_\alpha R = R_z R_y R_x', \; \partial_\beta R = R_z R_y' R_x, \; \partial_\gamma R = R_z' R_y R_x

    References
    ----------
    Zheng et al. (2023), Eq. 17.
    """
    a, b, g = (float(v) for v in np.asarray(angles, dtype=float))
    sa, ca, sb, cb, sg, cg = math.sin(a), math.cos(a), math.sin(b), math.cos(b), math.sin(g), math.cos(g)
    R = np.array(
        [
            [cb * cg, sa * sb * cg - ca * sg, ca * sb * cg + sa * sg],
            [cb * sg, ca * cg + sa * sb * sg, -sa * cg + ca * sb * sg],
            [-sb, sa * cb, ca * cb],
        ]
    )
    d_alpha = [
        [0.0, ca * sb * cg + sa * sg, -sa * sb * cg + ca * sg],
        [0.0, -sa * cg + ca * sb * sg, -ca * cg - sa * sb * sg],
        [0.0, ca * cb, -sa * cb],
    ]
    d_beta = [
        [-sb * cg, sa * cb * cg, ca * cb * cg],
        [-sb * sg, sa * cb * sg, ca * cb * sg],
        [-cb, -sa * sb, -ca * sb],
    ]
    d_gamma = [
        [-cb * sg, -sa * sb * sg - ca * cg, -ca * sb * sg + sa * cg],
        [cb * cg, -ca * sg + sa * sb * cg, sa * sg + ca * sb * cg],
        [0.0, 0.0, 0.0],
    ]
    return R, np.array([d_alpha, d_beta, d_gamma])


def _times_rows(M: FloatArray, a: FloatArray) -> FloatArray:
    """Rows ``M a_i`` for joints ``a`` (6, 3), summed left to right as the kernel does."""
    return M[None, :, 0] * a[:, 0:1] + M[None, :, 1] * a[:, 1:2] + M[None, :, 2] * a[:, 2:3]


def euler_leg_residual(geometry: Geometry | str, lengths: ArrayLike, y: ArrayLike) -> FloatArray:
    r"""Residuals of the rotation-matrix model, ``f_i(y) = |P + R a_i - b_i|^2 - l_i^2`` (Eq. 46).

    Parameters
    ----------
    geometry : Geometry or str
    lengths : array_like, shape (6,)
        Leg lengths, mm.
    y : array_like, shape (6,)
        ``(P_x, P_y, P_z, alpha, beta, gamma)``: mm and radians (Eq. 17).

    Returns
    -------
    ndarray, shape (6,), mm^2

    References
    ----------
    Zheng et al. (2023), Eqs. 17, 46; Sec. 4.4.
    """
    g = load_geometry(geometry)
    y = np.asarray(y, dtype=float)
    R, _ = euler_rotation_derivatives(y[3:])
    v = y[:3] + _times_rows(R, g.a) - g.b
    lengths = np.asarray(lengths, dtype=float)
    return (v[:, 0] * v[:, 0] + v[:, 1] * v[:, 1] + v[:, 2] * v[:, 2]) - lengths * lengths


def euler_leg_jacobian(geometry: Geometry | str, y: ArrayLike) -> FloatArray:
    r"""Analytic Jacobian of :func:`euler_leg_residual` with respect to ``y = (P, alpha, beta, gamma)``.

    Returns
    -------
    ndarray, shape (6, 6)

    Notes
    -----
    With :math:`v_i = P + R a_i - b_i`:

    .. math:: \frac{\partial f_i}{\partial P} = 2 v_i^T, \qquad
        \frac{\partial f_i}{\partial \phi_j} = 2 v_i^T \frac{\partial R}{\partial \phi_j} a_i

    References
    ----------
    Zheng et al. (2023), Eqs. 17, 46.
    """
    g = load_geometry(geometry)
    y = np.asarray(y, dtype=float)
    R, dR = euler_rotation_derivatives(y[3:])
    v = y[:3] + _times_rows(R, g.a) - g.b
    J = np.empty((6, 6))
    J[:, :3] = 2.0 * v
    for j in range(3):
        w = _times_rows(dR[j], g.a)
        J[:, 3 + j] = 2.0 * (v[:, 0] * w[:, 0] + v[:, 1] * w[:, 1] + v[:, 2] * w[:, 2])
    return J


# ---------------------------------------------------------------------------------------------
# the driver and the update rules (NumPy reference implementations)
# ---------------------------------------------------------------------------------------------
def _ops() -> dict[str, int]:
    return {
        "matrix_inversions": 0,
        "linear_solves": 0,
        "f_evaluations": 0,
        "f_evaluations_used_by_update": 0,
        "jacobian_evaluations": 0,
    }


class _Update:
    """One variant's update rule. ``ops`` is the counter the driver points at setup/loop."""

    ops: dict[str, int]

    def start(self, x: FloatArray, f: FloatArray) -> None:  # after f(x_0), before the loop
        return None

    def step(self, k: int, x: FloatArray, f: FloatArray) -> FloatArray:  # x_{k+1}
        raise NotImplementedError

    def accept(self, x: FloatArray, f: FloatArray, xn: FloatArray, fn: FloatArray) -> None:
        return None


def _solve(A: FloatArray, b: FloatArray) -> FloatArray:
    """LU solve (LAPACK getrf/getrs of scipy, the library the numba kernels call); raises LinAlgError if singular."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", sla.LinAlgWarning)  # ill-conditioning is handled by the guards
        return sla.solve(A, b, check_finite=False)


def _inv(A: FloatArray) -> FloatArray:
    """Explicit inverse (LAPACK getrf/getri of scipy, as the kernels); raises LinAlgError if singular."""
    return sla.inv(A, check_finite=False)


def _max_abs(v: FloatArray) -> float:
    return float(np.max(np.abs(v)))


def _drive(
    update: _Update, fun: Callable[[FloatArray], FloatArray], x0: FloatArray, cond: TerminationCondition
) -> tuple[FloatArray, int, list[float], list[FloatArray], int, dict[str, dict[str, int]]]:
    """Run an update rule to termination; same control flow as the kernels of :mod:`isolator.kernels`.

    Returns ``(x, iterations, history, iterates, status, ops)``; ``x`` is always finite.
    """
    ops = {"setup": _ops(), "loop": _ops()}
    update.ops = ops["setup"]
    x = np.array(x0, dtype=float)
    f = fun(x)
    ops["setup"]["f_evaluations"] += 1
    hist, its = [_max_abs(f)], [x.copy()]
    if not np.all(np.isfinite(f)):
        return x, 0, hist, its, _k.STATUS_NONFINITE, ops
    try:
        update.start(x, f)
    except np.linalg.LinAlgError:
        return x, 0, hist, its, _k.STATUS_SINGULAR, ops
    update.ops = ops["loop"]
    for k in range(cond.max_iter):
        if hist[k] <= cond.f_tol:
            return x, k, hist, its, _k.STATUS_CONVERGED, ops
        try:
            xn = update.step(k, x, f)
        except np.linalg.LinAlgError:
            return x, k, hist, its, _k.STATUS_SINGULAR, ops
        if not np.all(np.isfinite(xn)):
            return x, k, hist, its, _k.STATUS_NONFINITE, ops
        if _max_abs(xn) > cond.x_max:
            return x, k, hist, its, _k.STATUS_DIVERGED, ops
        fn = fun(xn)
        ops["loop"]["f_evaluations"] += 1
        if not np.all(np.isfinite(fn)):
            return x, k, hist, its, _k.STATUS_NONFINITE, ops
        try:
            update.accept(x, f, xn, fn)
        except np.linalg.LinAlgError:
            return x, k, hist, its, _k.STATUS_SINGULAR, ops
        x, f = xn, fn
        hist.append(_max_abs(f))
        its.append(x.copy())
    status = _k.STATUS_CONVERGED if hist[-1] <= cond.f_tol else _k.STATUS_MAX_ITER
    return x, cond.max_iter, hist, its, status, ops


class _Newton(_Update):
    r"""Newton-Raphson: :math:`x_{k+1} = x_k - J(x_k)^{-1} f(x_k)`, one LU solve per step (no explicit inverse)."""

    def __init__(self, jac: Callable[[FloatArray], FloatArray]) -> None:
        self.jac = jac

    def step(self, k: int, x: FloatArray, f: FloatArray) -> FloatArray:
        J = self.jac(x)
        self.ops["jacobian_evaluations"] += 1
        self.ops["linear_solves"] += 1
        self.ops["f_evaluations_used_by_update"] += 1
        return x - _solve(J, f)


def _NewtonDQ(Q: FloatArray) -> _Newton:
    """Eq. 33 on the eight quadratic equations, with :math:`J` of Eq. 35."""
    return _Newton(lambda x: jacobian(Q, x))


def _NewtonEuler(geometry: Geometry) -> _Newton:
    r"""Newton on the rotation-matrix model, :math:`y = (P, \alpha, \beta, \gamma)` (6 x 6)."""
    return _Newton(lambda y: euler_leg_jacobian(geometry, y))


class _BroydenPaper(_Update):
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


class _Broyden(_Update):
    r"""Ours: Broyden's good method on the inverse Jacobian, with a skip rule and restarts.

    Notes
    -----
    .. math::
        H_0 = J(x_0)^{-1},\quad x_{k+1} = x_k - H_k f(x_k),\quad
        H_{k+1} = H_k + \frac{(s_k - H_k y_k)\, s_k^T H_k}{s_k^T H_k y_k}

    (Sherman-Morrison inverse of Broyden's rank-one update of Eq. 34), ``s_k = x_{k+1} - x_k``,
    ``y_k = f(x_{k+1}) - f(x_k)``. Safeguards, exactly:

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


# ---------------------------------------------------------------------------------------------
# input handling and result assembly
# ---------------------------------------------------------------------------------------------
def paper_initial_guess(P: ArrayLike = PAPER_INITIAL_P, euler_deg: ArrayLike = PAPER_INITIAL_EULER_DEG) -> FloatArray:
    """Initial guess of Sec. 4.3 as a dual quaternion ``(q_r, q_d)``, vector parts first, ``q_d = P q_r/2``.

    ``P0 = (9, 4, 90)`` mm, Euler ``(11.5, 17, -11.5)`` deg by Eq. 17. The paper prints a different
    ``q_d0`` (claim K9).
    """
    return dual_quaternion_from_pose(
        np.asarray(P, dtype=float), rotation_from_euler(np.asarray(euler_deg, dtype=float), degrees=True)
    )


def _check_lengths(lengths: ArrayLike) -> FloatArray:
    try:
        arr = np.asarray(lengths, dtype=float)
    except (TypeError, ValueError):
        raise ValueError("lengths must be a numeric array of shape (6,) in mm") from None
    if arr.shape != (6,):
        raise ValueError(f"lengths must have shape (6,) in mm; got {arr.shape}")
    if not np.all(np.isfinite(arr)) or np.any(arr <= 0):
        raise ValueError(f"lengths must be finite and positive (mm); got {arr.tolist()}")
    return arr


def _check_x0(x0: ArrayLike | None) -> FloatArray:
    if x0 is None:
        return paper_initial_guess()
    try:
        arr = np.asarray(x0, dtype=float)
    except (TypeError, ValueError):
        raise ValueError("x0 must be a numeric array of shape (8,)") from None
    if arr.shape != (8,):
        raise ValueError(
            f"x0 must have shape (8,) ordered (q_r1, q_r2, q_r3, q_r0, q_d1, q_d2, q_d3, q_d0); got {arr.shape}"
        )
    if not np.all(np.isfinite(arr)):
        raise ValueError("x0 contains NaN or inf")
    if not np.any(arr[:4]):
        raise ValueError("x0 must have a nonzero real part q_r")
    return arr


def _check_backend(backend: str) -> str:
    if backend not in BACKENDS:
        raise ValueError(f"backend must be one of {', '.join(BACKENDS)}; got {backend!r}")
    return backend


def _decode(x: FloatArray) -> tuple[FloatArray, FloatArray] | None:
    with np.errstate(all="ignore"):
        P, R = pose_from_dual_quaternion(x)
    if np.all(np.isfinite(P)) and np.all(np.isfinite(R)):
        return P, R
    return None


def _finish(
    method: str,
    g: Geometry,
    lengths: FloatArray,
    Q: FloatArray,
    C: FloatArray,
    x0: FloatArray,
    iterates_dq: FloatArray,
    native: FloatArray,
    hist: FloatArray,
    iterations: int,
    status: int | str,
    cond: TerminationCondition,
    ops: dict[str, Any],
    backend: str,
    pose: tuple[FloatArray, FloatArray] | None = None,
    note: str = "",
) -> FKResult:
    x = iterates_dq[iterations]
    with np.errstate(all="ignore"):
        dq_hist = np.max(np.abs(residual(Q, C, iterates_dq)), axis=1)
    decoded = pose if pose is not None else _decode(x)
    fallback = ""
    if decoded is None:
        decoded = _decode(x0)
        fallback = " The returned iterate has no decodable pose (q_r = 0); P, R are those of x0."
        x = x0.copy()
    P, R = decoded
    try:
        leg_error = float(np.max(np.abs(leg_lengths(g, P, R) - lengths)))
    except ValueError:
        leg_error = math.inf
    name = status if isinstance(status, str) else _k.STATUS_NAMES[status]
    if isinstance(status, str):
        text = note
    else:
        text = f"{_STATUS_MESSAGES[status]} after {iterations} updates (f_tol={cond.f_tol:g})"
    passed = name == "converged"
    converged = bool(passed and leg_error <= cond.leg_tol)
    if passed and not converged:
        name = "leg_check_failed"
        text += (
            f"; but IK of the returned pose misses the input lengths by {leg_error:.3g} mm > leg_tol={cond.leg_tol:g}"
        )
    if converged:
        text += f"; IK check: max leg error {leg_error:.3g} mm <= {cond.leg_tol:g} mm"
    else:
        text += "; NOT converged: P, R are the last finite iterate, not a solution"
    text += fallback
    if note and not isinstance(status, str):
        text += f"; {note}"
    return FKResult(
        x=np.array(x, dtype=float),
        P=np.array(P, dtype=float),
        R=np.array(R, dtype=float),
        converged=converged,
        iterations=int(iterations),
        residual_history=np.asarray(hist[: iterations + 1], dtype=float),
        message=text,
        method=method,
        leg_error=leg_error,
        status=name,
        iterates=np.asarray(iterates_dq[: iterations + 1], dtype=float),
        native_iterates=np.asarray(native[: iterations + 1], dtype=float),
        dq_residual_history=dq_hist[: iterations + 1],
        operations=ops,
        backend=backend,
    )


def _setup(
    geometry: Geometry | str, lengths: ArrayLike, x0: ArrayLike | None, condition: TerminationCondition | None
) -> tuple[Geometry, FloatArray, FloatArray, FloatArray, FloatArray, TerminationCondition]:
    g = load_geometry(geometry)
    lengths = _check_lengths(lengths)
    x0 = _check_x0(x0)
    cond = TerminationCondition() if condition is None else condition
    if not isinstance(cond, TerminationCondition):
        raise ValueError(f"condition must be a TerminationCondition; got {type(cond).__name__}")
    Q, C = quadratic_system(g, lengths)
    return g, lengths, x0, Q, C, cond


def _dq_method(
    method: str,
    geometry: Geometry | str,
    lengths: ArrayLike,
    x0: ArrayLike | None,
    condition: TerminationCondition | None,
    backend: str,
    **kw: Any,
) -> FKResult:
    g, lengths, x0, Q, C, cond = _setup(geometry, lengths, x0, condition)
    backend = _check_backend(backend)
    if backend == "numba":
        args = (
            np.ascontiguousarray(Q),
            np.ascontiguousarray(C),
            x0.copy(),
            float(cond.f_tol),
            int(cond.max_iter),
            float(cond.x_max),
        )
        if method == "newton_dq":
            out = _k.newton_dq_kernel(*args)
        elif method == "broyden_paper":
            out = _k.broyden_paper_kernel(*args)
        else:
            out = _k.broyden_kernel(*args, int(kw.get("restart_after", 1)), float(kw.get("skip_tol", 1e-12)))
        _, n_it, hist, its, status, extra = out
        ops: dict[str, Any] = {"backend": "numba: operation counts are recorded by the numpy backend"}
        if method == "broyden":
            ops.update(restarts=int(extra[0]), skipped_updates=int(extra[1]))
        return _finish(method, g, lengths, Q, C, x0, its, its, hist, int(n_it), int(status), cond, ops, backend)
    if method == "newton_dq":
        upd: _Update = _NewtonDQ(Q)
    elif method == "broyden_paper":
        upd = _BroydenPaper(Q, C)
    else:
        upd = _Broyden(Q, int(kw.get("restart_after", 1)), float(kw.get("skip_tol", 1e-12)))
    x, n_it, hist, its, status, ops = _drive(upd, lambda z: residual(Q, C, z), x0, cond)
    if isinstance(upd, _Broyden):
        ops.update(restarts=upd.restarts, skipped_updates=upd.skipped)
    arr = np.asarray(its)
    return _finish(method, g, lengths, Q, C, x0, arr, arr, np.asarray(hist), n_it, status, cond, ops, backend)


def newton_dq(
    geometry: Geometry | str,
    lengths: ArrayLike,
    x0: ArrayLike | None = None,
    condition: TerminationCondition | None = None,
    backend: str = "numpy",
) -> FKResult:
    r"""Newton-Raphson on the dual-quaternion system (Eq. 33).

    Parameters
    ----------
    geometry : Geometry or str
        Joints, mm.
    lengths : array_like, shape (6,)
        Leg lengths, mm.
    x0 : array_like, shape (8,), optional
        Initial dual quaternion ``(q_r1, q_r2, q_r3, q_r0, q_d1, q_d2, q_d3, q_d0)``; default the
        paper's initial guess (:func:`paper_initial_guess`).
    condition : TerminationCondition, optional
    backend : {"numpy", "numba"}
        Reference implementation or the compiled kernel (same iterates).

    Returns
    -------
    FKResult

    Notes
    -----
    .. math:: x_{k+1} = x_k - J_x^q(x_k)^{-1} f(x_k), \quad J_x^q = x^T Q

    Each step evaluates ``J`` and solves one 8 x 8 system by LU (no explicit inverse).

    References
    ----------
    Zheng et al. (2023), Eqs. 32, 33, 35.
    """
    return _dq_method("newton_dq", geometry, lengths, x0, condition, backend)


def broyden_paper(
    geometry: Geometry | str,
    lengths: ArrayLike,
    x0: ArrayLike | None = None,
    condition: TerminationCondition | None = None,
    backend: str = "numpy",
) -> FKResult:
    r"""The enhanced Broyden iteration exactly as Eq. 40 prints it (see :class:`_BroydenPaper`).

    Parameters
    ----------
    geometry, lengths, x0, condition, backend
        As :func:`newton_dq`.

    Returns
    -------
    FKResult

    Notes
    -----
    .. math::
        U^{-1} = -\frac{1}{2 s_k^T s_k}\Big(E + \frac{x_k s_k^T}{s_k^T (x_k - 2 x_{k-1})}\Big),\;
        A_k^{-1} = A_{k-1}^{-1} - \frac{s_k s_k^T U^{-1} A_{k-1}^{-1}}{1 + s_k^T U^{-1} s_k},\;
        x_{k+1} = \tfrac12 x_k - A_k^{-1} C

    ``A_0^{-1} = J(x_0)^{-1}`` and ``x_1 = x_0/2 - A_0^{-1} C`` (a Newton step, by Eq. 36).

    References
    ----------
    Zheng et al. (2023), Eqs. 36-40.
    """
    return _dq_method("broyden_paper", geometry, lengths, x0, condition, backend)


def broyden(
    geometry: Geometry | str,
    lengths: ArrayLike,
    x0: ArrayLike | None = None,
    condition: TerminationCondition | None = None,
    backend: str = "numpy",
    restart_after: int = 1,
    skip_tol: float = 1e-12,
) -> FKResult:
    r"""Ours (not the paper's): Broyden's good method with Sherman-Morrison, skips and restarts.

    Parameters
    ----------
    geometry, lengths, x0, condition, backend
        As :func:`newton_dq`.
    restart_after : int
        Fresh ``J^{-1}`` after this many consecutive steps that do not reduce ``max|f|``.
    skip_tol : float
        Skip the rank-one update when ``|s^T H y| <= skip_tol |s| |H y|``.

    Returns
    -------
    FKResult

    Notes
    -----
    .. math:: x_{k+1} = x_k - H_k f(x_k), \quad
        H_{k+1} = H_k + \frac{(s_k - H_k y_k) s_k^T H_k}{s_k^T H_k y_k}, \quad H_0 = J(x_0)^{-1}

    References
    ----------
    Zheng et al. (2023), Eqs. 34, 38 (the update the paper starts from).
    """
    if isinstance(restart_after, bool) or not isinstance(restart_after, (int, np.integer)) or restart_after < 1:
        raise ValueError(f"restart_after must be a positive integer; got {restart_after!r}")
    if not (math.isfinite(skip_tol) and skip_tol >= 0):
        raise ValueError(f"skip_tol must be finite and >= 0; got {skip_tol!r}")
    return _dq_method(
        "broyden", geometry, lengths, x0, condition, backend, restart_after=restart_after, skip_tol=skip_tol
    )


def newton_euler(
    geometry: Geometry | str,
    lengths: ArrayLike,
    x0: ArrayLike | None = None,
    condition: TerminationCondition | None = None,
    backend: str = "numpy",
) -> FKResult:
    r"""Newton-Raphson on the traditional rotation-matrix model (Sec. 4.4, Fig. 10).

    Parameters
    ----------
    geometry, lengths, condition, backend
        As :func:`newton_dq`.
    x0 : array_like, shape (8,), optional
        Initial dual quaternion (vector parts first); converted to ``y_0 = (P, alpha, beta, gamma)``
        by Eqs. 20, 21 and the inverse of Eq. 17. Default the paper's initial guess.

    Returns
    -------
    FKResult
        ``residual_history`` holds this model's own residuals ``|P + R a_i - b_i|^2 - l_i^2``
        (mm^2); ``dq_residual_history`` the eight dual-quaternion residuals of Eq. 32 at the
        converted iterates; ``native_iterates`` the ``y_k`` (angles in radians).

    Notes
    -----
    .. math:: y_{k+1} = y_k - J_E(y_k)^{-1} f_E(y_k), \quad f_{E,i} = |P + R(\alpha,\beta,\gamma) a_i - b_i|^2 - l_i^2

    References
    ----------
    Zheng et al. (2023), Eqs. 17, 46; Sec. 4.4.
    """
    g, lengths, x0, Q, C, cond = _setup(geometry, lengths, x0, condition)
    backend = _check_backend(backend)
    P0, R0 = pose_from_dual_quaternion(x0)
    y0 = np.concatenate([P0, euler_from_rotation(R0)])
    if backend == "numba":
        _, n_it, hist, its, status, _ = _k.newton_euler_kernel(
            np.ascontiguousarray(g.a), np.ascontiguousarray(g.b), lengths, y0,
            float(cond.f_tol), int(cond.max_iter), float(cond.x_max),
        )  # fmt: skip
        n_it, status = int(n_it), int(status)
        ops: dict[str, Any] = {"backend": "numba: operation counts are recorded by the numpy backend"}
    else:
        _, n_it, hist_l, its_l, status, ops = _drive(
            _NewtonEuler(g), lambda y: euler_leg_residual(g, lengths, y), y0, cond
        )
        hist, its = np.asarray(hist_l), np.asarray(its_l)
    its = its[: n_it + 1]
    dq = np.array([dual_quaternion_from_pose(y[:3], rotation_from_euler(y[3:])) for y in its])
    y = its[n_it]
    pose = (np.array(y[:3]), rotation_from_euler(y[3:]))
    return _finish("newton_euler", g, lengths, Q, C, x0, dq, its, hist, n_it, status, cond, ops, backend, pose=pose)


def scipy_root(
    geometry: Geometry | str,
    lengths: ArrayLike,
    x0: ArrayLike | None = None,
    condition: TerminationCondition | None = None,
    method: str = "hybr",
) -> FKResult:
    r"""``scipy.optimize.root`` on the eight equations of Eq. 32 with the Jacobian of Eq. 35.

    Parameters
    ----------
    geometry, lengths, x0, condition
        As :func:`newton_dq`. ``condition.max_iter`` is not passed to scipy (its own defaults
        apply: ``maxfev = 200 (n + 1)`` for ``hybr``, ``100 (n + 1)`` for ``lm``); ``f_tol`` and
        ``leg_tol`` decide ``converged`` on the returned point.
    method : {"hybr", "lm"}
        MINPACK hybrd (Powell hybrid) or lmder (Levenberg-Marquardt). The result's ``method`` is
        ``scipy_hybr`` / ``scipy_lm``.

    Returns
    -------
    FKResult
        ``iterations`` = scipy's ``nfev``; ``residual_history`` = ``max|f|`` at every point where
        scipy evaluated ``f`` (``x_0`` first), ``iterates`` those points.

    References
    ----------
    Zheng et al. (2023), Eqs. 32, 35.
    """
    from scipy.optimize import root

    if method not in ("hybr", "lm"):
        raise ValueError(f"method must be 'hybr' or 'lm'; got {method!r}")
    g, lengths, x0, Q, C, cond = _setup(geometry, lengths, x0, condition)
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
    return _finish(
        f"scipy_{method}", g, lengths, Q, C, x0, its, its, hist, len(its) - 1, status, cond, ops, "scipy", note=note
    )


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
) -> FKResult:
    r"""Platform pose from six leg lengths (forward kinematics).

    Parameters
    ----------
    geometry : Geometry or str
        Joints ``a_i`` (platform frame), ``b_i`` (base frame), mm.
    lengths : array_like, shape (6,)
        Leg lengths, mm; finite and positive.
    x0 : array_like, shape (8,), optional
        Initial dual quaternion ``(q_r1, q_r2, q_r3, q_r0, q_d1, q_d2, q_d3, q_d0)`` (vector parts
        first, ``q_d = P q_r / 2``). ``None``: the paper's initial guess of Sec. 4.3,
        ``P0 = (9, 4, 90)`` mm, Euler ``(11.5, 17, -11.5)`` deg (Eq. 17).
    method : str
        One of :data:`METHODS`.
    tol : float
        ``f_tol`` of the residual test ``max |f_i| <= tol`` (the paper's eps).
    max_iter : int
        Maximum number of updates.
    leg_tol : float
        IK verification tolerance, mm (see :class:`TerminationCondition`).
    backend : {"numpy", "numba"}
        For the methods of :data:`KERNEL_METHODS`: reference or compiled kernel. Ignored by
        ``scipy_*``.

    Returns
    -------
    FKResult

    Raises
    ------
    ValueError
        Bad ``lengths``, ``x0``, ``method``, ``tol``, ``max_iter``, ``leg_tol`` or ``backend``.

    References
    ----------
    Zheng et al. (2023), Sec. 3.4, Sec. 4.3-4.4.
    """
    if method not in METHODS:
        raise ValueError(f"method must be one of {', '.join(METHODS)}; got {method!r}")
    try:
        cond = TerminationCondition(f_tol=tol, max_iter=max_iter, leg_tol=leg_tol)
    except ValueError as exc:
        msg = str(exc).replace("f_tol", "tol", 1) if str(exc).startswith("f_tol") else str(exc)
        raise ValueError(msg) from None
    _check_backend(backend)
    if method == "newton_dq":
        return newton_dq(geometry, lengths, x0, cond, backend)
    if method == "broyden_paper":
        return broyden_paper(geometry, lengths, x0, cond, backend)
    if method == "broyden":
        return broyden(geometry, lengths, x0, cond, backend)
    if method == "newton_euler":
        return newton_euler(geometry, lengths, x0, cond, backend)
    return scipy_root(geometry, lengths, x0, cond, method=method.removeprefix("scipy_"))


# ---------------------------------------------------------------------------------------------
# checks of Eqs. 34-40 against each other
# ---------------------------------------------------------------------------------------------
def _rel(a: FloatArray, b: FloatArray) -> float:
    return float(np.linalg.norm(a - b) / max(np.linalg.norm(b), np.finfo(float).tiny))


def eq40_consistency(
    Q: ArrayLike, C: ArrayLike, x_prev: ArrayLike, x_k: ArrayLike, A_prev: ArrayLike
) -> dict[str, float]:
    r"""Numerical consistency checks of Eqs. 34, 36, 37, 39, 40 at one step.

    Parameters
    ----------
    Q, C : array_like
        The system of Eq. 32 (``(8, 8, 8)`` and ``(8,)``).
    x_prev, x_k : array_like, shape (8,)
        ``x_{k-1}`` and ``x_k`` (``s_k = x_k - x_{k-1}``).
    A_prev : array_like, shape (8, 8)
        ``A_{k-1}`` (invertible).

    Returns
    -------
    dict of float
        Relative Frobenius differences (``~1e-15`` means the two sides agree):

        ``eq40_Uinv_vs_inv_U``
            Eq. 40's ``U^{-1}`` vs ``inv(U)``, ``U = -2 s^T s E + x_k s^T`` (Eq. 37).
        ``eq39_vs_inv_eq37``
            Eq. 39's ``A_k^{-1}`` vs ``inv(A_k)`` with ``A_k`` of Eq. 37 (factor 2).
        ``eq39_vs_inv_factor1``
            Eq. 39's ``A_k^{-1}`` vs ``inv(A_{k-1} + A_{k-1} s s^T U^{-1})`` (Eq. 37 without the 2).
        ``eq37_implicit_residual`` / ``factor1_implicit_residual``
            Residual of Eq. 34 after substituting Eq. 36 with ``J_k ~ A_k``, ``J_{k-1} ~ A_{k-1}``,
            i.e. ``A_k = A_{k-1} + (A_k x_k/2 - A_{k-1} x_{k-1}/2 - A_{k-1} s) s^T / s^T s``, for Eq. 37's
            ``A_k`` and for the factor-1 ``A_k``.
        ``eq34_exact_vs_eq37``
            Eq. 34 with the exact ``y_k = f(x_k) - f(x_{k-1})`` vs Eq. 37's ``A_k``.
        ``secant_residual_eq39``
            ``|A_k s_k - y_k| / |y_k|`` for Eq. 39's ``A_k`` (Broyden's secant equation).
        ``x1_newton_identity``
            ``x_k/2 - J(x_k)^{-1} C`` vs the Newton step ``x_k - J(x_k)^{-1} f(x_k)`` (Eq. 36).

    References
    ----------
    Zheng et al. (2023), Eqs. 34-40.
    """
    Q = np.asarray(Q, dtype=float)
    C = np.asarray(C, dtype=float)
    xp = np.asarray(x_prev, dtype=float)
    x = np.asarray(x_k, dtype=float)
    A = np.asarray(A_prev, dtype=float)
    n = x.size
    E = np.eye(n)
    s = x - xp
    ss = s @ s
    U = -2.0 * ss * E + np.outer(x, s)
    Uinv40 = -(E + np.outer(x, s) / (s @ (x - 2.0 * xp))) / (2.0 * ss)
    Ainv = np.linalg.inv(A)
    Ainv39 = Ainv - np.outer(s, s) @ Uinv40 @ Ainv / (1.0 + s @ Uinv40 @ s)
    A37 = A + 2.0 * A @ np.outer(s, s) @ np.linalg.inv(U)
    A1 = A + A @ np.outer(s, s) @ np.linalg.inv(U)

    def implicit(Ak: FloatArray) -> float:
        rhs = A + np.outer(0.5 * Ak @ x - 0.5 * A @ xp - A @ s, s) / ss
        return _rel(Ak, rhs)

    y = residual(Q, C, x) - residual(Q, C, xp)
    A34 = A + np.outer(y - A @ s, s) / ss
    Ak39 = np.linalg.inv(Ainv39)
    J = jacobian(Q, x)
    newton = x - np.linalg.solve(J, residual(Q, C, x))
    paper = 0.5 * x - np.linalg.solve(J, C)
    return {
        "eq40_Uinv_vs_inv_U": _rel(Uinv40, np.linalg.inv(U)),
        "eq39_vs_inv_eq37": _rel(Ainv39, np.linalg.inv(A37)),
        "eq39_vs_inv_factor1": _rel(Ainv39, np.linalg.inv(A1)),
        "eq37_implicit_residual": implicit(A37),
        "factor1_implicit_residual": implicit(A1),
        "eq34_exact_vs_eq37": _rel(A37, A34),
        "secant_residual_eq39": _rel(Ak39 @ s, y),
        "x1_newton_identity": _rel(paper, newton),
    }


def pose_errors(P: ArrayLike, R: ArrayLike, P_ref: ArrayLike, R_ref: ArrayLike) -> tuple[FloatArray, FloatArray]:
    """Position error |P - P_ref| (mm) and rotation angle of ``R_ref^T R`` (degrees), batched over ``(...,)``."""
    P = np.asarray(P, dtype=float)
    R = np.asarray(R, dtype=float)
    dp = np.linalg.norm(P - np.asarray(P_ref, dtype=float), axis=-1)
    M = np.einsum("ji,...jk->...ik", np.asarray(R_ref, dtype=float), R)
    c = (np.trace(M, axis1=-2, axis2=-1) - 1.0) / 2.0
    w = np.stack([M[..., 2, 1] - M[..., 1, 2], M[..., 0, 2] - M[..., 2, 0], M[..., 1, 0] - M[..., 0, 1]], -1)
    return dp, np.degrees(np.arctan2(np.linalg.norm(w, axis=-1) / 2.0, c))


# ---------------------------------------------------------------------------------------------
# the fk_convergence stage (Sec. 4.3-4.5, Figs. 9-11)
# ---------------------------------------------------------------------------------------------
TRACE_COLUMNS = (
    "iteration", "q_r1", "q_r2", "q_r3", "q_r0", "q_d1", "q_d2", "q_d3", "q_d0", "max_abs_f",
    "pose_error_mm", "orientation_error_deg", "max_abs_f_dq", "P_x", "P_y", "P_z",
    "alpha_deg", "beta_deg", "gamma_deg",
)  # fmt: skip
CONVERGENCE_COLUMNS = (
    "method", "converged", "iterations", "final_residual", "position_error_mm", "orientation_error_deg",
    "message", "status", "leg_error_mm", "kernel_max_rel_diff",
)  # fmt: skip


def trace_table(result: FKResult, P_ref: ArrayLike, R_ref: ArrayLike) -> Any:
    """One row per iterate of ``result``: ``x`` components, residuals and the error vs a reference pose.

    ``max_abs_f`` is the solver's own residual (``newton_euler``: the rotation-matrix model's),
    ``max_abs_f_dq`` that of the dual-quaternion system (Eq. 32) at the converted iterate; the pose
    columns decode each iterate by Eqs. 20-21 (angles by the inverse of Eq. 17, degrees).
    """
    import pandas as pd

    its = result.iterates
    with np.errstate(all="ignore"):
        P, R = pose_from_dual_quaternion(its)
        dp, dr = pose_errors(P, R, P_ref, R_ref)
        eul = euler_from_rotation(R, degrees=True)
    if result.method == "newton_euler":  # its own unknowns, exactly
        P = result.native_iterates[:, :3]
        eul = np.degrees(result.native_iterates[:, 3:])
    cols: dict[str, Any] = {"iteration": np.arange(len(its))}
    for j, name in enumerate(TRACE_COLUMNS[1:9]):
        cols[name] = its[:, j]
    cols.update(
        max_abs_f=result.residual_history, pose_error_mm=dp, orientation_error_deg=dr,
        max_abs_f_dq=result.dq_residual_history, P_x=P[:, 0], P_y=P[:, 1], P_z=P[:, 2],
        alpha_deg=eul[:, 0], beta_deg=eul[:, 1], gamma_deg=eul[:, 2],
    )  # fmt: skip
    return pd.DataFrame(cols, columns=list(TRACE_COLUMNS))


def _per_iteration(ops: Mapping[str, Any], iterations: int) -> dict[str, Any]:
    loop = ops.get("loop", {})
    out: dict[str, Any] = {}
    for key in (
        "matrix_inversions",
        "linear_solves",
        "f_evaluations",
        "f_evaluations_used_by_update",
        "jacobian_evaluations",
    ):
        v = loop.get(key)
        out[key] = v if isinstance(v, str) or v is None else (v / iterations if iterations else 0.0)
    return out


def convergence_study(
    geometry_cfg: Mapping[str, Any] | str,
    test_pose: Mapping[str, Any],
    initial_guess: Mapping[str, Any],
    tolerance: float,
    max_iter: int,
    registry: Mapping[str, Any],
    methods: tuple[str, ...] = METHODS,
    artefact_dir: str = "results/fk",
) -> dict[str, Any]:
    """The Sec. 4.3-4.4 experiment: every solver from the paper's initial guess to the test pose.

    Parameters
    ----------
    geometry_cfg : mapping or str
        ``geometry:`` config (joints in mm).
    test_pose, initial_guess : mapping
        ``{P: [mm x3], euler_deg: [alpha, beta, gamma]}`` (Eq. 17, degrees).
    tolerance : float
        ``f_tol`` (the paper's eps = 1e-4).
    max_iter : int
    registry : mapping
        Claims registry (paper values of F1, F2, F3, F5).
    methods : tuple of str
    artefact_dir : str
        Folder named in the evidence.

    Returns
    -------
    dict
        ``traces`` (method -> DataFrame, :data:`TRACE_COLUMNS`), ``convergence`` (DataFrame,
        :data:`CONVERGENCE_COLUMNS`), ``operations`` (DataFrame), ``eq40_checks`` (DataFrame),
        ``verdicts`` (list of Verdict for F1, F2, F3, F5), ``results`` (method -> FKResult).

    References
    ----------
    Zheng et al. (2023), Sec. 3.4, Sec. 4.3-4.5, Figs. 9-11.
    """
    import pandas as pd

    from .ledger import Verdict, paper_value

    g = load_geometry(geometry_cfg)
    P_ref = np.asarray(test_pose["P"], dtype=float)
    R_ref = rotation_from_euler(np.asarray(test_pose["euler_deg"], dtype=float), degrees=True)
    lengths = leg_lengths(g, P_ref, R_ref)
    x0 = paper_initial_guess(initial_guess["P"], initial_guess["euler_deg"])
    results: dict[str, FKResult] = {}
    traces: dict[str, Any] = {}
    rows, op_rows = [], []
    for m in methods:
        res = forward_kinematics(g, lengths, x0, method=m, tol=tolerance, max_iter=max_iter)
        diff: float | None = None
        if m in KERNEL_METHODS:  # the compiled kernel must reproduce the reference iterates
            kres = forward_kinematics(g, lengths, x0, method=m, tol=tolerance, max_iter=max_iter, backend="numba")
            if kres.iterations != res.iterations:
                diff = math.inf
            else:
                a, b = res.native_iterates, kres.native_iterates
                diff = float(np.max(np.linalg.norm(a - b, axis=1) / np.linalg.norm(a, axis=1)))
        results[m] = res
        traces[m] = trace_table(res, P_ref, R_ref)
        dp, dr = pose_errors(res.P, res.R, P_ref, R_ref)
        rows.append(
            {
                "method": m, "converged": res.converged, "iterations": res.iterations,
                "final_residual": float(res.residual_history[-1]), "position_error_mm": float(dp),
                "orientation_error_deg": float(dr), "message": res.message, "status": res.status,
                "leg_error_mm": res.leg_error, "kernel_max_rel_diff": diff,
            }
        )  # fmt: skip
        per = _per_iteration(res.operations, res.iterations)
        setup = res.operations.get("setup", {})
        op_rows.append(
            {
                "method": m, "iterations": res.iterations,
                **{f"setup_{k}": setup.get(k) for k in ("matrix_inversions", "linear_solves", "f_evaluations", "jacobian_evaluations")},
                **{f"per_iteration_{k}": v for k, v in per.items()},
                "restarts": res.operations.get("restarts"),
            }
        )  # fmt: skip
    conv = pd.DataFrame(rows, columns=list(CONVERGENCE_COLUMNS))
    ops_df = pd.DataFrame(op_rows)

    # consistency of Eqs. 34-40 at the first Eq. 40 step of the paper's run
    Q, C = quadratic_system(g, lengths)
    x1 = 0.5 * x0 - np.linalg.solve(jacobian(Q, x0), C)
    checks = eq40_consistency(Q, C, x0, x1, jacobian(Q, x0))
    eq40_df = pd.DataFrame([{"check": k, "relative_difference": v} for k, v in checks.items()])

    verdicts = []
    bp = results.get("broyden_paper")
    if bp is not None:
        pv = paper_value(registry, "F1")
        steps = bp.iterations if bp.converged else None
        ok = bp.converged and steps == int(pv["iterations"])
        dp, dr = pose_errors(bp.P, bp.R, P_ref, R_ref)
        verdicts.append(
            Verdict(
                "F1",
                {
                    "converges": bool(bp.converged),
                    "iterations": steps,
                    "updates_run": bp.iterations,
                    "final_max_abs_f": float(bp.residual_history[-1]),
                    "status": bp.status,
                    "position_error_mm": float(dp),
                    "orientation_error_deg": float(dr),
                    "time_ms": "decided by the timing study",
                },
                "reproduced" if ok else "not_reproduced",
                f"Eq. 40 exactly as printed (x_1 = x_0/2 - J(x_0)^-1 C, a Newton step) from P0=(9,4,90) mm, Euler "
                f"(11.5,17,-11.5) deg to the test pose with eps={tolerance:g} on max|f|: "
                + (
                    f"converged in {bp.iterations} updates (paper 19)"
                    if bp.converged
                    else f"does not converge, status {bp.status} after {bp.iterations} updates, max|f| stalls at "
                    f"{bp.residual_history[-1]:.6g} with the pose {float(dp):.3g} mm / {float(dr):.3g} deg off"
                )
                + "; Eq. 37's factor 2 is inconsistent with Eq. 39 "
                f"(rel. diff {checks['eq39_vs_inv_eq37']:.2g}) while Eq. 40's U^-1 is the exact Sherman-Morrison inverse "
                f"(rel. diff {checks['eq40_Uinv_vs_inv_U']:.1g}); the 0.004 ms is left to the timing study; "
                f"{artefact_dir}/trace_broyden_paper.csv, {artefact_dir}/eq40_checks.csv.",
            )  # fmt: skip
        )
    counts = ""
    if "newton_euler" in results and "newton_dq" in results:
        ne, nd = results["newton_euler"].iterations, results["newton_dq"].iterations
        counts = (
            f" (newton_euler, newton_dq) = ({ne}, {nd}) updates, ({ne + 1}, {nd + 1}) iterates including x_0, "
            "paper (7, 10)."
        )
    for cid, m, name in (
        ("F2", "newton_euler", "rotation-matrix (Euler) Newton"),
        ("F3", "newton_dq", "dual-quaternion Newton"),
    ):
        r = results.get(m)
        if r is None:
            continue
        pv = int(paper_value(registry, cid)["iterations"])
        ok = r.converged and r.iterations == pv
        verdicts.append(
            Verdict(
                cid,
                {
                    "iterations": r.iterations if r.converged else None,
                    "converged": r.converged,
                    "iterates_including_x0": r.iterations + 1,
                    "final_max_abs_f": float(r.residual_history[-1]),
                    "time_ms": "decided by the timing study",
                },
                "reproduced" if ok else "not_reproduced",
                f"{name} from the Sec. 4.3 initial guess, eps={tolerance:g} on max|f|: {r.iterations} updates "
                f"(paper {pv}); iterations counted as updates for every method, an integer claim needs equality;"
                f"{counts} See {artefact_dir}/convergence.csv, {artefact_dir}/trace_{m}.csv.",
                abs_error=float(abs(r.iterations - pv)),
                tolerance=0.0,
            )  # fmt: skip
        )
    if bp is not None:
        loop = bp.operations["loop"]
        per = _per_iteration(bp.operations, bp.iterations)
        inv_free = loop["matrix_inversions"] == 0 and loop["linear_solves"] == 0
        f_free = loop["f_evaluations_used_by_update"] == 0
        others = "; ".join(
            f"{m}: {_fmt_ops(_per_iteration(results[m].operations, results[m].iterations))}"
            for m in ("newton_dq", "newton_euler", "broyden")
            if m in results
        )
        verdicts.append(
            Verdict(
                "F5",
                {
                    "inverse_free_after_first_step": bool(inv_free),
                    "f_free_update": bool(f_free),
                    "setup": {
                        k: bp.operations["setup"][k]
                        for k in ("matrix_inversions", "f_evaluations", "jacobian_evaluations")
                    },
                    "per_iteration": per,
                },
                "reproduced" if inv_free else "not_reproduced",
                f"Counted in the implementation of Eq. 40 ({bp.iterations} updates): after the one inversion of "
                f"J(x_0) the loop has {loop['matrix_inversions']} inversions and {loop['linear_solves']} linear solves "
                f"(U^-1 and A_k^-1 are closed-form rank-one formulas) and its update uses no f "
                f"({loop['f_evaluations_used_by_update']} uses), but f is still evaluated once per iteration for the "
                f"eps test on max|f|; the update uses Q only through A_0 and C, which is why it cannot converge (F1). "
                f"Per iteration elsewhere: {others}; {artefact_dir}/operation_counts.csv.",
            )  # fmt: skip
        )
    return {
        "traces": traces, "convergence": conv, "operations": ops_df, "eq40_checks": eq40_df,
        "verdicts": verdicts, "results": results,
    }  # fmt: skip


def _fmt_ops(per: Mapping[str, Any]) -> str:
    def f(v: Any) -> str:
        return v if isinstance(v, str) else f"{v:.3g}"

    return (
        f"{f(per['matrix_inversions'])} inversions, {f(per['linear_solves'])} solves, "
        f"{f(per['f_evaluations'])} f evaluations"
    )
