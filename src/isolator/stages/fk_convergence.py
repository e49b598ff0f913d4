"""The fk_convergence stage: every FK method from the paper's initial guess to its test pose (Sec. 4.3-4.5, Figs. 9-11).

:func:`run` parses the stage's geometry once and runs every method of
:data:`isolator.fk.methods.METHODS` with the NumPy reference (:mod:`isolator.fk.reference`: the
convergence table, the operation counts and the verdicts F1, F2, F3, F5) and the methods of
:data:`isolator.fk.methods.COMPILED_METHODS` also with the compiled driver (:mod:`isolator.fk.compiled`),
whose recorded iterates are the traces of Figs. 9-11 (the ``scipy_*`` traces are scipy's own points);
``compiled_max_rel_diff`` of the table is the largest relative difference between the two backends'
iterates. :func:`eq40_consistency` checks Eqs. 34-40 against each other. Conventions are in
``docs/equations.md``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np
import pandas as pd
from numpy.typing import ArrayLike, NDArray

from ..checks import check_choice
from ..fk.methods import METHODS, REGISTRY
from ..fk.reference import FKResult, forward_kinematics, paper_initial_guess, pose_errors
from ..geometry import Geometry, load_geometry
from ..kinematics import leg_lengths
from ..ledger import Verdict, paper_value, under_reading
from ..model.quadratic import jacobian, quadratic_system, residual
from ..quaternion import dual_quaternion_from_pose, euler_from_rotation, pose_from_dual_quaternion, rotation_from_euler

FloatArray = NDArray[np.float64]

__all__ = [
    "run",
    "trace_table",
    "eq40_consistency",
    "TRACE_COLUMNS",
    "CONVERGENCE_COLUMNS",
    "CERTIFICATE_COLUMNS",
    "certificate_table",
]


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
    "message", "status", "leg_error_mm", "compiled_max_rel_diff",
)  # fmt: skip
CERTIFICATE_COLUMNS = (
    "method", "converged", "certified", "h", "eta", "lipschitz", "existence_radius", "uniqueness_radius",
    "unique_radius_mm", "unique_radius_deg", "scale_mm", "rounding_margin", "distance_to_test_pose",
    "is_test_pose", "message",
)  # fmt: skip


def certificate_table(results: Mapping[str, FKResult], x_ref: ArrayLike) -> pd.DataFrame:
    """One row per method: the Kantorovich certificate of its answer (:func:`isolator.fk.certificate.certify`, Eqs. 32, 35).

    Radii and ``eta`` are in the certificate's scaled frame (lengths / ``scale_mm``);
    ``distance_to_test_pose`` is ``min |x' -+ x_ref'|`` in that frame and ``is_test_pose`` says whether the
    test pose's root lies in the certified existence ball (a certified answer with ``is_test_pose`` False
    is another assembly mode).
    """
    x_ref = np.asarray(x_ref, dtype=float)
    rows = []
    for m, r in results.items():
        c = r.certificate
        d = np.array([1.0] * 4 + [1.0 / c.scale_mm] * 4)
        dist = float(min(np.linalg.norm(d * (r.x - x_ref)), np.linalg.norm(d * (r.x + x_ref))))
        rows.append(
            {
                "method": m, "converged": r.converged, "certified": r.certified, "h": c.h, "eta": c.eta,
                "lipschitz": c.lipschitz, "existence_radius": c.existence_radius,
                "uniqueness_radius": c.uniqueness_radius, "unique_radius_mm": r.unique_radius_mm,
                "unique_radius_deg": r.unique_radius_deg, "scale_mm": c.scale_mm,
                "rounding_margin": c.rounding_margin, "distance_to_test_pose": dist,
                "is_test_pose": bool(r.certified and dist <= c.existence_radius), "message": c.message,
            }
        )  # fmt: skip
    return pd.DataFrame(rows, columns=list(CERTIFICATE_COLUMNS))


def trace_table(result: FKResult, P_ref: ArrayLike, R_ref: ArrayLike) -> pd.DataFrame:
    """One row per iterate of ``result``: ``x`` components, residuals and the error vs a reference pose.

    ``max_abs_f`` is the solver's own residual (``newton_euler``: the rotation-matrix model's),
    ``max_abs_f_dq`` that of the dual-quaternion system (Eq. 32) at the converted iterate; the pose
    columns decode each iterate by Eqs. 20-21 (angles by the inverse of Eq. 17, degrees).
    """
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


def run(
    geometry: Geometry | str | Mapping[str, Any],
    test_pose: Mapping[str, Any],
    initial_guess: Mapping[str, Any],
    tolerance: float,
    max_iter: int,
    registry: Mapping[str, Any],
    methods: tuple[str, ...] = METHODS,
    artefact_dir: str = "results/fk",
) -> dict[str, Any]:
    """The fk_convergence stage, the Sec. 4.3-4.4 experiment: every method from the paper's initial guess to the test pose.

    Parameters
    ----------
    geometry : Geometry, str or mapping
        The ``geometry:`` config section (or a variant name, or a Geometry), parsed once by
        :func:`isolator.geometry.load_geometry`; joints in mm.
    test_pose, initial_guess : mapping
        ``{P: [mm x3], euler_deg: [alpha, beta, gamma]}`` (Eq. 17, degrees).
    tolerance : float
        ``f_tol`` (the paper's eps = 1e-4).
    max_iter : int
    registry : mapping
        Claims registry (paper values of F1, F2, F3, F5).
    methods : tuple of str
        Names of :data:`isolator.fk.methods.METHODS`.
    artefact_dir : str
        Folder named in the evidence.

    Returns
    -------
    dict
        ``traces`` (method -> DataFrame, :data:`TRACE_COLUMNS`), ``convergence`` (DataFrame,
        :data:`CONVERGENCE_COLUMNS`), ``operations`` (DataFrame), ``eq40_checks`` (DataFrame),
        ``verdicts`` (list of Verdict for F1, F2, F3, F5), ``results`` (method -> FKResult of the
        reference), ``compiled`` (method -> FKResult of the compiled driver), ``certificates``
        (DataFrame, :data:`CERTIFICATE_COLUMNS`, :func:`certificate_table`).

    References
    ----------
    Zheng et al. (2023), Sec. 3.4, Sec. 4.3-4.5, Figs. 9-11.
    """
    for m in methods:
        check_choice(m, "method", METHODS)
    g = load_geometry(geometry)
    tolerance, max_iter = float(tolerance), int(max_iter)
    P_ref = np.asarray(test_pose["P"], dtype=float)
    R_ref = rotation_from_euler(np.asarray(test_pose["euler_deg"], dtype=float), degrees=True)
    lengths = leg_lengths(g, P_ref, R_ref)
    x0 = paper_initial_guess(initial_guess["P"], initial_guess["euler_deg"])
    results: dict[str, FKResult] = {}
    compiled: dict[str, FKResult] = {}
    traces: dict[str, Any] = {}
    rows, op_rows = [], []
    for m in methods:
        res = forward_kinematics(g, lengths, x0, method=m, tol=tolerance, max_iter=max_iter, trace=True)
        diff: float | None = None
        traced = res
        if REGISTRY[m].compiled:  # the traces are the compiled driver's; it must follow the reference
            traced = compiled[m] = forward_kinematics(
                g, lengths, x0, method=m, tol=tolerance, max_iter=max_iter, backend="numba", trace=True
            )
            if traced.iterations != res.iterations or traced.status != res.status:
                diff = math.inf
            else:
                a, b = res.native_iterates, traced.native_iterates
                diff = float(np.max(np.linalg.norm(a - b, axis=1) / np.linalg.norm(a, axis=1)))
        results[m] = res
        traces[m] = trace_table(traced, P_ref, R_ref)
        dp, dr = pose_errors(res.P, res.R, P_ref, R_ref)
        rows.append(
            {
                "method": m, "converged": res.converged, "iterations": res.iterations,
                "final_residual": float(res.residual_history[-1]), "position_error_mm": float(dp),
                "orientation_error_deg": float(dr), "message": res.message, "status": res.status,
                "leg_error_mm": res.leg_error, "compiled_max_rel_diff": diff,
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
                # the reading "iterations count the iterates including x_0" (one counting for F2 and F3)
                under={"iterates_with_x0": under_reading(
                    {"iterations": r.iterations + 1 if r.converged else None}, float(abs(r.iterations + 1 - pv)), 0.0,
                    f"{r.iterations + 1} iterates including x_0 (paper {pv})",
                    "reproduced" if r.converged and r.iterations + 1 == pv else "not_reproduced",
                )},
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
        "verdicts": verdicts, "results": results, "compiled": compiled,
        "certificates": certificate_table(results, dual_quaternion_from_pose(P_ref, R_ref)),
    }  # fmt: skip


def _fmt_ops(per: Mapping[str, Any]) -> str:
    def f(v: Any) -> str:
        return v if isinstance(v, str) else f"{v:.3g}"

    return (
        f"{f(per['matrix_inversions'])} inversions, {f(per['linear_solves'])} solves, "
        f"{f(per['f_evaluations'])} f evaluations"
    )
