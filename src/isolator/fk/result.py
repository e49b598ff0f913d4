"""What a forward-kinematics run is asked and what it returns: :class:`TerminationCondition`, :class:`FKResult`.

Also the assembly of an :class:`FKResult` from a run of any driver (the NumPy reference
:func:`isolator.fk.reference.drive`, the compiled driver or scipy): decoding the pose (Eqs. 20, 21),
the IK verification (Eq. 46) and the message; and :func:`pose_errors`, the one pose-error function of
the package. Conventions are in ``docs/equations.md``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..geometry import Geometry
from ..kinematics import leg_lengths
from ..model.quadratic import residual
from ..quaternion import pose_from_dual_quaternion
from . import methods as M
from .certificate import Certificate, certify

FloatArray = NDArray[np.float64]

__all__ = ["TerminationCondition", "FKResult", "Problem", "finish", "outcome_message", "pose_errors"]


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
        ``max |f_i|`` of the solver's own residuals at ``x_0 .. x_iterations``; shape ``(1,)`` (the
        returned iterate only) for ``forward_kinematics(..., trace=False)``, as ``iterates``,
        ``native_iterates`` and ``dq_residual_history``. For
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
    certified : bool
        ``converged`` **and** the Kantorovich certificate of ``x`` holds (:func:`isolator.fk.certificate.certify`,
        Eqs. 32, 35): a root lies within ``certificate.existence_radius`` of ``x`` and no other root nearby.
        ``False`` for every non-converged result.
    unique_radius_mm, unique_radius_deg : float
        Every other pose with these leg lengths is at least this far from ``(P, R)`` in position (mm) or
        in rotation (degrees); ``0.0`` when not certified.
    certificate : Certificate or None
        The certificate of the returned ``x`` (computed also for a non-converged result, whose
        ``certified`` is nevertheless ``False``); ``None`` only for an :class:`FKResult` built by hand.
    other_mode_mm, other_mode_deg : float or None
        ``method="all_modes"`` only: position (mm) and rotation (degrees) distance from ``(P, R)`` to the
        nearest other real assembly mode with the same leg lengths (``inf`` if there is none).
    assembly_modes : AssemblyModes or None
        ``method="all_modes"`` only: every mode found (:func:`isolator.fk.homotopy.assembly_modes`).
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
    certified: bool = False
    unique_radius_mm: float = 0.0
    unique_radius_deg: float = 0.0
    certificate: Certificate | None = None
    other_mode_mm: float | None = None
    other_mode_deg: float | None = None
    assembly_modes: Any = None


def pose_errors(P: ArrayLike, R: ArrayLike, P_ref: ArrayLike, R_ref: ArrayLike) -> tuple[FloatArray, FloatArray]:
    """Position error ``|P - P_ref|`` (mm) and rotation angle of ``R_ref^T R`` (degrees), batched over ``(...,)``.

    ``P, P_ref`` of shape ``(..., 3)``, ``R, R_ref`` of shape ``(..., 3, 3)`` (broadcast against each
    other). The angle is ``atan2(|w| / 2, (tr M - 1) / 2)`` with ``w`` the axial vector of ``M = R_ref^T R``.
    """
    P, R = np.asarray(P, dtype=float), np.asarray(R, dtype=float)
    P_ref, R_ref = np.asarray(P_ref, dtype=float), np.asarray(R_ref, dtype=float)
    dp = np.linalg.norm(P - P_ref, axis=-1)
    M = np.einsum("...ji,...jk->...ik", R_ref, R)
    c = (np.trace(M, axis1=-2, axis2=-1) - 1.0) / 2.0
    w = np.stack([M[..., 2, 1] - M[..., 1, 2], M[..., 0, 2] - M[..., 2, 0], M[..., 1, 0] - M[..., 0, 1]], -1)
    return dp, np.degrees(np.arctan2(np.linalg.norm(w, axis=-1) / 2.0, c))


# ---------------------------------------------------------------------------------------------
# result assembly
# ---------------------------------------------------------------------------------------------
def _decode(x: FloatArray) -> tuple[FloatArray, FloatArray] | None:
    with np.errstate(all="ignore"):
        P, R = pose_from_dual_quaternion(x)
    if np.all(np.isfinite(P)) and np.all(np.isfinite(R)):
        return P, R
    return None


@dataclass(frozen=True)
class Problem:
    """One forward-kinematics problem, validated: the method, the geometry, lengths, ``(Q, C)`` of Eq. 32, ``x_0``."""

    method: str
    g: Geometry
    lengths: FloatArray
    Q: FloatArray
    C: FloatArray
    x0: FloatArray
    cond: TerminationCondition


def outcome_message(
    status: int | str, iterations: int, leg_error: float, cond: TerminationCondition, note: str = ""
) -> tuple[str, str, bool]:
    """``(status name, message, converged)`` of a run: the residual test's outcome and the IK check (Eq. 46)."""
    name = status if isinstance(status, str) else M.STATUS_NAMES[status]
    if isinstance(status, str):
        text = note
    else:
        text = f"{M.STATUS_MESSAGES[status]} after {iterations} updates (f_tol={cond.f_tol:g})"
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
    return name, text, converged


def finish(
    pb: Problem,
    iterates_dq: FloatArray,
    native: FloatArray,
    hist: FloatArray,
    iterations: int,
    status: int | str,
    ops: dict[str, Any],
    backend: str,
    pose: tuple[FloatArray, FloatArray] | None = None,
    note: str = "",
    certificate: Certificate | None = None,
    trace: bool = True,
) -> FKResult:
    """The :class:`FKResult` of a run: ``iterates_dq`` (dual quaternions) and ``native`` (the method's unknowns),
    ``hist`` (``max|f|``), ``status`` (a code of :mod:`isolator.fk.methods` or a string for scipy).

    The pose is decoded from the returned iterate (Eqs. 20, 21) unless ``pose`` is given; ``converged``
    needs the residual test **and** the IK check of Eq. 46 within ``leg_tol``; ``certified`` needs
    ``converged`` and the Kantorovich certificate of the returned ``x`` on the dual-quaternion system
    (Eq. 32; for ``newton_euler`` the dual quaternion of its pose), computed here unless ``certificate``
    (a :class:`~isolator.fk.certificate.Certificate` of that ``x``) is given.

    ``trace=False`` (the lean API): ``iterates_dq``, ``native`` and ``hist`` may hold only the returned
    iterate (one row, then ``iterations`` still counts the updates); the histories of the result then hold
    only the returned iterate.
    """
    cond = pb.cond
    last = iterations if len(hist) > iterations else len(hist) - 1
    if not trace:
        iterates_dq, native, hist = iterates_dq[last : last + 1], native[last : last + 1], hist[last : last + 1]
        last = 0
    x = iterates_dq[last]
    with np.errstate(all="ignore"):
        dq_hist = np.max(np.abs(residual(pb.Q, pb.C, iterates_dq)), axis=1)
    decoded = pose if pose is not None else _decode(x)
    fallback = ""
    if decoded is None:
        decoded = _decode(pb.x0)
        fallback = " The returned iterate has no decodable pose (q_r = 0); P, R are those of x0."
        x = pb.x0.copy()
    P, R = decoded
    try:
        leg_error = float(np.max(np.abs(leg_lengths(pb.g, P, R) - pb.lengths)))
    except ValueError:
        leg_error = math.inf
    name, text, converged = outcome_message(status, iterations, leg_error, cond, note)
    text += fallback
    if note and not isinstance(status, str):
        text += f"; {note}"
    cert = certificate if certificate is not None else certify(pb.g, pb.lengths, x)
    certified = bool(converged and cert.certified)
    return FKResult(
        x=np.array(x, dtype=float),
        P=np.array(P, dtype=float),
        R=np.array(R, dtype=float),
        converged=converged,
        iterations=int(iterations),
        residual_history=np.asarray(hist[: last + 1], dtype=float),
        message=text,
        method=pb.method,
        leg_error=leg_error,
        status=name,
        iterates=np.asarray(iterates_dq[: last + 1], dtype=float),
        native_iterates=np.asarray(native[: last + 1], dtype=float),
        dq_residual_history=dq_hist[: last + 1],
        operations=ops,
        backend=backend,
        certified=certified,
        unique_radius_mm=float(cert.unique_radius_mm) if certified else 0.0,
        unique_radius_deg=float(cert.unique_radius_deg) if certified else 0.0,
        certificate=cert,
    )
