r"""Exact singular-locus polynomials (Eqs. 49, 50): derivation, factorisation, certificates, JSON, evaluation.

A locus polynomial is ``det J_x^q`` (Eq. 47) with ``q_d = P q_r / 2`` (Eq. 48, project sign; see
:mod:`isolator.singular.exact`): in ``(P_x, P_y, P_z)`` at a fixed orientation (Eq. 49, the position
locus) or in ``(q_r1, q_r2, q_r3, q_r0)`` at a fixed position (Eq. 50, the orientation locus). The
compiled grid evaluator (:func:`compile_grid_evaluator`) samples one on a 3-D grid for
:mod:`isolator.singular.surface`.

References
----------
Zheng et al. (2023), Sec. 5, Eqs. 47-50.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import sympy as sp
from numpy.typing import ArrayLike, NDArray

from .exact import (
    DET_RELATION_FACTOR,
    P_SYMBOLS,
    Q_SYMBOLS,
    ExactGeometry,
    dq_jacobian_exact,
    exact_determinant,
    exact_number,
    groebner_basis,
    line_jacobian_exact,
)

FloatArray = NDArray[np.float64]

__all__ = [
    "LocusPolynomial",
    "position_locus",
    "orientation_locus",
    "similar_hexagon_certificate",
    "verify_det_relation",
    "polynomial_row",
    "polynomial_to_json",
    "polynomial_from_json",
    "evaluate_polynomial",
    "compile_grid_evaluator",
    "GRID_MODES",
]


@dataclass
class LocusPolynomial:
    """An exact singular-locus polynomial ``det J_x^q`` of one case.

    Attributes
    ----------
    case : str
        Case name, e.g. ``fig12b``.
    geometry : str
    kind : str
        ``position`` (Eq. 49: variables ``P_x, P_y, P_z`` in mm at a fixed ``q_r``) or
        ``orientation`` (Eq. 50: variables ``q_r1, q_r2, q_r3, q_r0`` at a fixed ``P``).
    fixed : tuple
        The exact fixed quaternion ``(q_r1, q_r2, q_r3, q_r0)`` or position ``(P_x, P_y, P_z)``.
    poly : sympy.Poly
        ``det J_x^q`` (Eq. 47) with ``q_d = P q_r / 2``; coefficients over QQ (or QQ[sqrt3, cos, sin]).
    factors : list of (sympy.Expr, int)
        Irreducible factors over QQ (rational joints only) with multiplicities; the constant first.
    locus_factor : sympy.Expr or None
        The product of the factors that can vanish on the real locus (drops constants and powers
        of ``|q_r|^2``, which is 1 on the unit sphere).
    relation_verified : bool
        ``det J_x^q == 2^13 det J_line`` (times ``|q_r|^4`` for the orientation form) exactly.
    seconds : float
        Wall time of the exact derivation.
    """

    case: str
    geometry: str
    kind: str
    fixed: tuple
    poly: sp.Poly
    factors: list = field(default_factory=list)
    locus_factor: Any = None
    relation_verified: bool = False
    seconds: float = 0.0
    route: str = "8x8 DomainMatrix det"

    @property
    def variables(self) -> tuple[sp.Symbol, ...]:
        return tuple(self.poly.gens)

    @property
    def identically_zero(self) -> bool:
        return self.poly.is_zero

    @property
    def degree(self) -> int:
        return -1 if self.poly.is_zero else int(self.poly.total_degree())

    @property
    def terms(self) -> int:
        return 0 if self.poly.is_zero else len(self.poly.terms())


def _factorise(lp: LocusPolynomial) -> None:
    if lp.poly.is_zero:
        lp.factors, lp.locus_factor = [], None
        return
    if lp.poly.domain != sp.QQ:
        lp.factors = [(lp.poly.as_expr(), 1)]
        lp.locus_factor = lp.poly.as_expr()
        return
    c, fl = sp.factor_list(lp.poly.as_expr(), *lp.variables)
    lp.factors = [(sp.Integer(1) * c, 1)] + [(f, m) for f, m in fl]
    qq = sum(v * v for v in Q_SYMBOLS)
    keep = [f**m for f, m in fl if sp.expand(f - qq) != 0 and sp.Poly(f, *lp.variables).total_degree() > 0]
    lp.locus_factor = sp.Mul(*keep) if keep else sp.Integer(1)


def similar_hexagon_certificate(eg: ExactGeometry) -> dict[str, Any]:
    r"""Exact certificate that a geometry is architecturally singular (``det J = 0`` at every pose).

    Applies when ``a_i = (r_a p_i, z_a)`` and ``b_i = (r_b p_i, z_b)`` with unit directions
    ``p_i`` (the Sec. 2.2 formulas: similar planar hexagons with radial legs). The Plücker
    coordinates of leg ``i`` (direction ``w_i = P + R a_i - b_i``, moment ``b_i x w_i``) are
    quadratic in ``p_i``:

    .. math:: L_i = C(P, R)\, \mu(p_i), \quad \mu(p) = (1, p_x, p_y, p_x^2, p_x p_y, p_y^2),

    and the six ``mu(p_i)`` are linearly dependent because ``p_x^2 + p_y^2 = 1`` (the joints lie
    on circles): ``det J_line^T = det C \cdot det[\mu(p_1) .. \mu(p_6)] = 0``. The factorisation is
    verified for symbolic ``P``, ``R`` (nine independent entries), ``r_a, r_b, z_a, z_b``.

    Returns
    -------
    dict
        ``applies`` (bool), ``factorisation_verified``, ``det_M_mu`` (exact, as text), ``rank_M_mu``.

    References
    ----------
    Zheng et al. (2023), Sec. 2.2 (the joint formulas), Eq. 47.
    """
    a, b = eg.a, eg.b

    G = groebner_basis(eg)

    def red(e: Any) -> Any:
        e = sp.expand(e)
        if G is not None and e.free_symbols & set(eg.extra_gens):
            e = G.reduce(e)[1]
        return sp.expand(e)

    za, zb = a[0, 2], b[0, 2]
    ra2, rb2 = red(a[0, 0] ** 2 + a[0, 1] ** 2), red(b[0, 0] ** 2 + b[0, 1] ** 2)
    ok = all(red(a[i, 2] - za) == 0 and red(b[i, 2] - zb) == 0 for i in range(6))
    ok = ok and all(red(a[i, 0] ** 2 + a[i, 1] ** 2 - ra2) == 0 and red(b[i, 0] ** 2 + b[i, 1] ** 2 - rb2) == 0 for i in range(6))
    # b_i^xy = k a_i^xy with one k: a_x b_y - a_y b_x = 0 and a . b = ra rb
    ok = ok and all(red(a[i, 0] * b[i, 1] - a[i, 1] * b[i, 0]) == 0 for i in range(6))
    if not ok:
        return {"applies": False, "factorisation_verified": False, "det_M_mu": "", "rank_M_mu": -1}
    px, py, Ra, Rb, Za, Zb = sp.symbols("p_x p_y r_a r_b z_a z_b")
    Rm = sp.Matrix(3, 3, sp.symbols("R11:14 R21:24 R31:34"))
    Pv = sp.Matrix(P_SYMBOLS)
    av = sp.Matrix([Ra * px, Ra * py, Za])
    bv = sp.Matrix([Rb * px, Rb * py, Zb])
    w = Pv + Rm * av - bv
    L = list(w) + list(bv.cross(w))
    mono = [sp.Integer(1), px, py, px**2, px * py, py**2]
    Cm = sp.Matrix([[sp.Poly(sp.expand(Lk), px, py).coeff_monomial(m) for m in mono] for Lk in L])
    fact_ok = all(sp.expand(L[k] - sum(Cm[k, j] * mono[j] for j in range(6))) == 0 for k in range(6))
    # rows mu(a_i^xy) = mu(r_a p_i) = mu(p_i) diag(1, r_a, r_a, r_a^2, r_a^2, r_a^2): same rank as [mu(p_i)]
    Mmu = sp.Matrix([[red(m.subs({px: a[i, 0], py: a[i, 1]}, simultaneous=True)) for m in mono] for i in range(6)])
    det_mu = red(Mmu.det(method="berkowitz"))
    Mf = np.array(Mmu.subs(eg.values).evalf(30).tolist(), dtype=float)
    rank = np.linalg.matrix_rank(Mf / np.abs(Mf).max(axis=0), tol=1e-10)
    return {"applies": True, "factorisation_verified": bool(fact_ok), "det_M_mu": str(det_mu), "rank_M_mu": int(rank),
            "radii_squared": [str(ra2), str(rb2)], "z": [str(za), str(zb)]}


def verify_det_relation(lp: LocusPolynomial, eg: ExactGeometry, points: int = 4) -> bool:
    r"""Check exactly that the 8 x 8 polynomial equals ``2^13`` times the line-Jacobian one.

    Notes
    -----
    Position case (unit ``q_r`` fixed): :math:`\det J_x^q(P) = 2^{13} \det J_{line}(P)`.
    Orientation case (``P`` fixed): :math:`\det J_x^q(q)\,|q|^4 = 2^{13} \det J^h_{line}(q)`,
    both sides homogeneous of degree 12 in ``q``; checked by exact equality at ``points`` random
    rational (not unit) quaternions (the position case as a polynomial identity).

    References
    ----------
    Zheng et al. (2023), Eq. 47.
    """
    if lp.kind == "position":
        M = line_jacobian_exact(eg, list(lp.fixed), list(P_SYMBOLS))
        d6 = exact_determinant(M, P_SYMBOLS, eg)
        return bool((lp.poly - DET_RELATION_FACTOR * d6).is_zero)
    # orientation form: exact equality at rational points (the identity is proved in the module Notes;
    # the full degree-12 6x6 expansion costs minutes)
    rng = np.random.default_rng(len(lp.case) + 7)
    for _ in range(points):
        q = [sp.Rational(int(v), 97) for v in rng.integers(-97, 98, 4)]
        if all(v == 0 for v in q):
            q[3] = sp.Integer(1)
        n2 = sum(v * v for v in q)
        d6 = exact_determinant(line_jacobian_exact(eg, q, list(lp.fixed)), (), eg).as_expr()
        lhs = lp.poly.as_expr().subs(dict(zip(Q_SYMBOLS, q, strict=True))) * n2**2
        if sp.expand(lhs - DET_RELATION_FACTOR * d6) != 0:
            return False
    return True


def _derive_locus(eg: ExactGeometry, case: str, kind: str, fixed: tuple, q_r: Sequence[Any], P: Sequence[Any],
                  gens: Sequence[sp.Symbol], verify: bool) -> LocusPolynomial:
    """``det J_x^q(q_r, P q_r / 2)`` in ``gens`` (Eqs. 47, 48), factorised and (optionally) checked against ``2^13 det J_leg``."""
    t0 = time.perf_counter()
    poly = exact_determinant(dq_jacobian_exact(eg, q_r, P), gens, eg)
    lp = LocusPolynomial(case, eg.name, kind, fixed, poly)
    _factorise(lp)
    if verify:
        lp.relation_verified = verify_det_relation(lp, eg)
    lp.seconds = time.perf_counter() - t0
    return lp


def position_locus(eg: ExactGeometry, q_r: Sequence[Any], case: str = "", verify: bool = True) -> LocusPolynomial:
    r"""Position-singular locus (Eq. 49): ``det J_x^q`` in ``(P_x, P_y, P_z)`` at a fixed ``q_r``.

    Parameters
    ----------
    eg : ExactGeometry
    q_r : sequence of 4 Rationals
        Exact unit quaternion ``(q_r1, q_r2, q_r3, q_r0)`` (:func:`rational_unit_quaternion`).
    case : str
    verify : bool
        Also verify the ``2^13`` relation exactly (:func:`verify_det_relation`).

    Returns
    -------
    LocusPolynomial

    Notes
    -----
    .. math:: \det J_x^q\big(q_r, \tfrac12 P q_r\big) = \sum f_k^r P_x^i P_y^j P_z^k \quad (\text{Eq. 49})

    References
    ----------
    Zheng et al. (2023), Eqs. 47-49.
    """
    q = tuple(sp.nsimplify(v) for v in q_r)
    if sum(v * v for v in q) != 1:
        raise ValueError(f"q_r must be an exactly unit quaternion; |q_r|^2 = {sum(v * v for v in q)}")
    return _derive_locus(eg, case, "position", q, q, P_SYMBOLS, P_SYMBOLS, verify)


def orientation_locus(eg: ExactGeometry, P: Sequence[Any], case: str = "", verify: bool = True) -> LocusPolynomial:
    r"""Orientation-singular locus (Eq. 50): ``det J_x^q`` in ``(q_r1, q_r2, q_r3, q_r0)`` at fixed ``P``.

    ``q_d`` is eliminated by ``q_d = P q_r / 2`` (Eq. 48, project sign), so the result is a
    homogeneous polynomial of degree 8 in ``q_r`` (each row of ``J_x^q`` is linear in ``x``).

    Parameters
    ----------
    eg : ExactGeometry
    P : sequence of 3 numbers
        Position, mm (converted exactly from their decimal text).
    case : str
    verify : bool

    Returns
    -------
    LocusPolynomial

    References
    ----------
    Zheng et al. (2023), Eqs. 47, 48, 50.
    """
    Pe = tuple(exact_number(v) for v in P)
    return _derive_locus(eg, case, "orientation", Pe, Q_SYMBOLS, Pe, Q_SYMBOLS, verify)


def _factor_summary(lp: LocusPolynomial) -> str:
    if lp.identically_zero:
        return "0"
    parts = []
    for f, m in lp.factors:
        fp = sp.Poly(f, *lp.variables)
        if fp.total_degree() == 0:
            parts.append(f"const={float(f):.6g}" if lp.poly.domain == sp.QQ else "const")
            continue
        qq = sp.expand(f - sum(v * v for v in Q_SYMBOLS)) == 0
        label = "|q_r|^2" if qq else f"deg{fp.total_degree()}/{len(fp.terms())}terms"
        parts.append(label + (f"^{m}" if m > 1 else ""))
    return " * ".join(parts)


def polynomial_row(lp: LocusPolynomial) -> dict[str, Any]:
    """One row of ``polynomials.csv`` for a locus polynomial."""
    lf = lp.locus_factor
    if lf is None:
        lf_deg, lf_terms = -1, 0
    else:
        lfp = sp.Poly(lf, *lp.variables)
        lf_deg, lf_terms = int(lfp.total_degree()), len(lfp.terms())
    return {
        "case": lp.case,
        "geometry": lp.geometry,
        "kind": lp.kind,
        "variables": " ".join(str(v) for v in lp.variables),
        "fixed": " ".join(str(v) for v in lp.fixed),
        "fixed_float": " ".join(f"{float(v):.10g}" for v in lp.fixed),
        "degree": lp.degree,
        "terms": lp.terms,
        "homogeneous": bool(lp.poly.is_homogeneous) if not lp.identically_zero else False,
        "factors": _factor_summary(lp),
        "locus_factor_degree": lf_deg,
        "locus_factor_terms": lf_terms,
        "identically_zero": lp.identically_zero,
        "det_relation_verified": lp.relation_verified,
        "route": lp.route,
        "seconds": round(lp.seconds, 3),
    }


def polynomial_to_json(lp: LocusPolynomial, eg: ExactGeometry) -> dict[str, Any]:
    """Machine-readable form: monomial exponents, exact coefficient strings and float values."""
    terms = []
    if not lp.identically_zero:
        for mon, c in lp.poly.terms():
            ce = lp.poly.domain.to_sympy(c)
            terms.append({"exponents": list(mon), "coefficient": str(ce), "value": float(sp.N(ce.subs(eg.values), 30))})
    return {
        "case": lp.case,
        "geometry": lp.geometry,
        "kind": lp.kind,
        "variables": [str(v) for v in lp.variables],
        "fixed": [str(v) for v in lp.fixed],
        "fixed_float": [float(v) for v in lp.fixed],
        "identically_zero": lp.identically_zero,
        "degree": lp.degree,
        "terms": terms,
    }


def polynomial_from_json(d: Mapping[str, Any]) -> tuple[NDArray[np.int64], FloatArray]:
    """Exponents ``(n_terms, n_vars)`` and float coefficients of a JSON polynomial."""
    nv = len(d["variables"])
    if not d["terms"]:
        return np.zeros((0, nv), dtype=np.int64), np.zeros(0)
    e = np.array([t["exponents"] for t in d["terms"]], dtype=np.int64)
    c = np.array([t["value"] for t in d["terms"]], dtype=float)
    return e, c


def evaluate_polynomial(exponents: ArrayLike, coefficients: ArrayLike, X: ArrayLike, absolute: bool = False) -> FloatArray:
    """Evaluate ``sum_k c_k prod_j X_j^{e_kj}`` at points ``X`` (..., n_vars) in plain numpy
    (reference route; ``absolute=True`` gives ``sum |c_k| |X|^e``, the rounding scale)."""
    e = np.asarray(exponents)
    c = np.asarray(coefficients, dtype=float)
    X = np.asarray(X, dtype=float)
    if absolute:
        c, X = np.abs(c), np.abs(X)
    mon = np.prod(X[..., None, :] ** e, axis=-1)
    return mon @ c


# ---------------------------------------------------------------------------------------------
# fast grid evaluation (numba, multivariate Horner scheme)
# ---------------------------------------------------------------------------------------------
def _horner_source(exponents: NDArray[np.int64], coefficients: FloatArray, names: Sequence[str]) -> str:
    """Nested Horner expression of a polynomial as Python source (shared prefixes evaluated once)."""
    if len(coefficients) == 0:
        return "0.0"
    terms = {tuple(int(v) for v in e): float(c) for e, c in zip(exponents, coefficients, strict=True)}

    def rec(tm: dict[tuple, float], j: int) -> str:
        if j == len(names):
            return repr(sum(tm.values()))
        groups: dict[int, dict[tuple, float]] = {}
        for e, c in tm.items():
            groups.setdefault(e[j], {})[e] = c
        deg = max(groups)
        expr = None
        for k in range(deg, -1, -1):
            inner = rec(groups[k], j + 1) if k in groups else None
            if expr is None:
                expr = inner if inner is not None else "0.0"
            else:
                expr = f"({expr})*{names[j]}" + (f"+({inner})" if inner is not None else "")
        return expr or "0.0"

    return rec(terms, 0)


GRID_MODES = ("position", "rotvec_deg", "quaternion_vector")


def compile_grid_evaluator(exponents: ArrayLike, coefficients: ArrayLike, mode: str):  # noqa: ANN201
    r"""Compile a numba kernel evaluating a locus polynomial on a 3-D tensor grid.

    Parameters
    ----------
    exponents : array_like, shape (n_terms, n_vars)
    coefficients : array_like, shape (n_terms,)
    mode : str
        ``position``: variables ``(P_x, P_y, P_z)`` = the grid coordinates (mm);
        ``rotvec_deg``: variables ``(q_r1, q_r2, q_r3, q_r0)`` of the rotation vector given by the
        grid coordinates in degrees (:func:`quaternion_from_rotvec_deg`);
        ``quaternion_vector``: ``(q_r1, q_r2, q_r3)`` = grid coordinates, ``q_r0 = sqrt(1 - |v|^2)``
        (``nan`` outside the unit ball).

    Returns
    -------
    callable
        ``f(ax0, ax1, ax2) -> ndarray (n0, n1, n2)``, parallel over the first axis, and
        ``f.points(X) -> ndarray (n,)`` for grid coordinates ``X`` (n, 3).

    Notes
    -----
    The polynomial is emitted as a multivariate Horner scheme (one multiply-add per term, each
    shared prefix evaluated once) and compiled with ``numba.njit(parallel=True, fastmath=True)``.

    References
    ----------
    Zheng et al. (2023), Eqs. 49, 50.
    """
    import numba

    if mode not in GRID_MODES:
        raise ValueError(f"mode must be one of {', '.join(GRID_MODES)}; got {mode!r}")
    e = np.asarray(exponents, dtype=np.int64)
    c = np.asarray(coefficients, dtype=float)
    nv = 3 if mode == "position" else 4
    if e.size and e.shape[1] != nv:
        raise ValueError(f"exponents must have {nv} columns for mode {mode!r}; got {e.shape}")
    names = ["v0", "v1", "v2"] if nv == 3 else ["v0", "v1", "v2", "v3"]
    body = _horner_source(e, c, names)
    if mode == "position":
        pre = "v0 = X; v1 = Y; v2 = Z"
    elif mode == "rotvec_deg":
        pre = (
            "k = 0.008726646259971648\n"  # pi / 360: half angle per degree
            "        hx = X * k; hy = Y * k; hz = Z * k\n"
            "        th = math.sqrt(hx * hx + hy * hy + hz * hz)\n"
            "        s = math.sin(th) / th if th > 1e-12 else 1.0\n"
            "        v0 = hx * s; v1 = hy * s; v2 = hz * s; v3 = math.cos(th)"
        )
    else:
        pre = (
            "r2 = 1.0 - X * X - Y * Y - Z * Z\n"
            "        v0 = X; v1 = Y; v2 = Z; v3 = math.sqrt(r2) if r2 >= 0.0 else math.nan"
        )
    src = f"""
def _point(X, Y, Z):
        {pre}
        return {body}

def _grid(ax0, ax1, ax2, out):
    for i in numba.prange(ax0.shape[0]):
        for j in range(ax1.shape[0]):
            for l in range(ax2.shape[0]):
                out[i, j, l] = _point(ax0[i], ax1[j], ax2[l])

def _points(X, out):
    for n in numba.prange(X.shape[0]):
        out[n] = _point(X[n, 0], X[n, 1], X[n, 2])
"""
    ns: dict[str, Any] = {"math": math, "numba": numba}
    exec(compile(src, f"<locus-{mode}>", "exec"), ns)  # noqa: S102  (generated from the polynomial)
    point = numba.njit(fastmath=True, inline="always")(ns["_point"])
    ns["_point"] = point
    grid = numba.njit(parallel=True, fastmath=True)(ns["_grid"])
    pts = numba.njit(parallel=True, fastmath=True)(ns["_points"])

    def evaluate(ax0: ArrayLike, ax1: ArrayLike, ax2: ArrayLike) -> FloatArray:
        a0, a1, a2 = (np.ascontiguousarray(a, dtype=float) for a in (ax0, ax1, ax2))
        out = np.empty((a0.size, a1.size, a2.size))
        grid(a0, a1, a2, out)
        return out

    def points(X: ArrayLike) -> FloatArray:
        X = np.ascontiguousarray(X, dtype=float).reshape(-1, 3)
        out = np.empty(X.shape[0])
        pts(X, out)
        return out

    evaluate.points = points  # type: ignore[attr-defined]
    evaluate.mode = mode  # type: ignore[attr-defined]
    return evaluate
