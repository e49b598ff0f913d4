r"""Singularity analysis of Sec. 5 (Eqs. 47-50, Figs. 12-13), decided in exact arithmetic.

Conventions
-----------
* ``x = (q_r1, q_r2, q_r3, q_r0, q_d1, q_d2, q_d3, q_d0)``: real part ``q_r`` then dual part
  ``q_d``, each quaternion **vector part first, scalar last**.
* Dual-part sign: ``q_d = P q_r / 2`` (``P = 2 q_d q_r*``), the expansion of Eq. 21 (see
  :mod:`isolator.quaternion`). Eq. 48 as printed is ``q_d = -P q_r / 2``; substituting it instead
  maps every polynomial ``g(P)`` to ``g(-P)`` (same degree, same number of terms).
* A pose is ``(P, R)``: platform origin ``P`` in mm (base frame) and rotation ``R`` (platform to
  base); Euler angles ``(alpha, beta, gamma)`` by Eq. 17, in degrees where a name says ``_deg``.
* ``J_x^q`` (Eq. 47) has rows ``x^T Q_i``, ``Q_i`` the symmetric Hessians of
  :func:`isolator.model.symbolic_quadratic_system` (Eqs. 27, 31).
* The classical line Jacobian of the legs has rows ``(w_i, m_i)`` with ``w_i = P + R a_i - b_i``
  (unnormalised; ``e_i = w_i / l_i`` normalised) and the moment ``m_i`` of the leg line about a
  reference point; its determinant does not depend on the reference point (a unimodular column
  operation), so the library uses the base origin (``m_i = b_i x w_i``) in exact work and the
  platform origin (:func:`isolator.stiffness.line_jacobian`) in floating point.

The determinant relation
------------------------
On the unit dual quaternions (``|q_r| = 1``, ``q_r . q_d = 0``)

.. math:: \det J_x^q = 2^{13} \det J_{line} = 2^{13} \Big(\prod_i l_i\Big) \det J_{line}^{(e)} ,

Proof: take the basis ``[T | N]`` of the tangent space (``T``: velocities of ``x`` under the
twist ``(v, omega)``, ``qdot_r = omega q_r / 2``, ``qdot_d = (v q_r + P omega q_r / 2) / 2``) and of
the normal space (``N``: gradients ``(2 q_r, 0)`` and ``(q_d, q_r)`` of the constraints
``f_7, f_8``). Then ``J [T N]`` is block triangular with blocks ``2 J_line`` (``df_i/dt =
2 w_i . (v + omega x R a_i)``) and ``diag(4, 1 + |q_d|^2)``, and ``det [T N] = (4 + |P|^2) / 128``,
so ``det J = 2^6 det J_line * 4 (1 + |P|^2 / 4) * 128 / (4 + |P|^2) = 2^13 det J_line``.
:func:`verify_det_relation` checks it exactly for each polynomial, the tests at random poses.

Consequences used below: at fixed orientation the locus is a polynomial of degree at most 3 in
``P`` (only one row of the direction block carries ``P`` after row differences, and any three
moments ``b_k x P`` are orthogonal to ``P``); ``det J_x^q`` restricted to ``q_d = P q_r / 2`` is
homogeneous of degree 8 in ``q_r`` and satisfies ``det J_x^q(q) |q|^4 = 2^13 det J_line^h(q)``
with ``R`` replaced by the homogeneous ``q v q*``.

References
----------
Zheng et al. (2023), Symmetry 15, 562, Sec. 5, Eqs. 47-50, Figs. 12-13.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from fractions import Fraction
from functools import lru_cache
from typing import Any

import numpy as np
import pandas as pd
import sympy as sp
from numpy.typing import ArrayLike, NDArray
from sympy.polys.matrices import DomainMatrix

from .geometry import PAPER_DIMENSIONS, Geometry, joints_from_formula_exact, load_geometry, paper_table_joints_exact
from .ledger import Verdict, paper_value
from .model import jacobian as dq_rows_jacobian
from .model import quadratic_system, symbolic_quadratic_system
from .quaternion import (
    quaternion_from_rotation,
    rotation_from_euler,
    rotation_from_quaternion,
)

FloatArray = NDArray[np.float64]

__all__ = [
    "DET_RELATION_FACTOR",
    "P_SYMBOLS",
    "Q_SYMBOLS",
    "ExactGeometry",
    "exact_geometry",
    "control_geometry",
    "rational_unit_quaternion",
    "dq_jacobian",
    "line_jacobian_batch",
    "dq_jacobian_exact",
    "line_jacobian_exact",
    "exact_determinant",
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
    "quaternion_from_rotvec_deg",
    "grid_axes",
    "sample_surface",
    "extract_surface",
    "condition_numbers",
    "conditioning_table",
    "exact_random_determinants",
    "position_margin",
    "rotation_margin",
    "margins_table",
    "singularity_verdicts",
    "proportional_coordinates",
    "bench_grid_eval",
    "fig12_quaternions",
    "locus_cases",
    "polynomial_stage",
    "relation_check",
    "numeric_geometries",
    "dual_quaternions",
]

DET_RELATION_FACTOR = 2**13
P_SYMBOLS: tuple[sp.Symbol, ...] = tuple(sp.symbols("P_x P_y P_z", real=True))
Q_SYMBOLS: tuple[sp.Symbol, ...] = tuple(sp.symbols("q_r1 q_r2 q_r3 q_r0", real=True))
_R3, _C, _S = sp.symbols("sqrt3 cos_theta sin_theta", real=True)


# ---------------------------------------------------------------------------------------------
# exact geometries
# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class ExactGeometry:
    """Joints in exact arithmetic.

    Attributes
    ----------
    name : str
        ``paper_table``, ``paper_formula`` or ``control``.
    a, b : sympy.Matrix, shape (6, 3)
        Platform / base joints, mm; entries are Rationals or polynomials over QQ in the
        algebraic generators :attr:`extra_gens`.
    extra_gens : tuple of sympy.Symbol
        Generators standing for irrational constants (``sqrt3``, ``cos_theta``, ``sin_theta``).
    relations : tuple of sympy.Expr
        A Groebner basis of the relations they satisfy (``sqrt3**2 - 3``,
        ``cos_theta**2 + sin_theta**2 - 1``); results are reduced modulo it, so a coefficient is
        zero exactly when it vanishes for every outrigger angle.
    values : dict
        Floating-point values of the generators (for numeric evaluation).
    numeric : Geometry
        The same joints in floating point.
    """

    name: str
    a: sp.Matrix
    b: sp.Matrix
    extra_gens: tuple[sp.Symbol, ...]
    relations: tuple[sp.Expr, ...]
    values: dict[sp.Symbol, float]
    numeric: Geometry


def _exact_number(v: Any) -> sp.Rational:
    return sp.Rational(str(v)) if isinstance(v, float) else sp.nsimplify(v)


def exact_geometry(spec: str | Mapping[str, Any] = "paper_table", control: Mapping[str, Any] | None = None) -> ExactGeometry:
    r"""Exact joints of a geometry variant.

    Parameters
    ----------
    spec : str or mapping
        ``"paper_table"`` (the Sec. 4.1 table as Rationals), ``"paper_formula"`` (the Sec. 2.2
        formulas with ``sqrt(3)``, ``cos(theta)``, ``sin(theta)`` as algebraic generators and the
        dimensions ``u, d, s`` of the mapping or the paper's), ``"control"`` (see
        :func:`control_geometry`; needs ``control``), or a ``geometry:`` config mapping whose
        ``variant`` is one of these or ``custom`` (joints converted to Rationals from their decimal text).
    control : mapping, optional
        ``{perturbation_mm, seed}`` for the control geometry.

    Returns
    -------
    ExactGeometry

    Raises
    ------
    ValueError
        Unknown variant.

    Notes
    -----
    .. math:: a_i = [(u + s\cos\theta)c_i, -s\sin\theta], \quad b_i = [(d - s\cos\theta)c_i, s\sin\theta]

    References
    ----------
    Zheng et al. (2023), Sec. 2.2 and Sec. 4.1.
    """
    cfg: dict[str, Any] = {"variant": spec} if isinstance(spec, str) else dict(spec)
    variant = cfg.get("variant", "paper_table")
    dims = {k: cfg.get(k, v) for k, v in PAPER_DIMENSIONS.items()}
    if variant == "paper_table":
        a, b = paper_table_joints_exact()
        return ExactGeometry("paper_table", a, b, (), (), {}, load_geometry({"variant": "paper_table", **dims}))
    if variant == "paper_formula":
        th = sp.Symbol("theta_exact")
        a, b = joints_from_formula_exact(None, _exact_number(dims["u"]), _exact_number(dims["d"]), _exact_number(dims["s"]), th)
        sub = {sp.sqrt(3): _R3, sp.cos(th): _C, sp.sin(th): _S}
        a = a.subs(sub)
        b = b.subs(sub)
        theta = math.radians(float(dims["theta_deg"]))
        values = {_R3: math.sqrt(3.0), _C: math.cos(theta), _S: math.sin(theta)}
        return ExactGeometry(
            "paper_formula",
            a,
            b,
            (_R3, _C, _S),
            (_R3**2 - 3, _C**2 + _S**2 - 1),
            values,
            load_geometry({"variant": "paper_formula", **dims}),
        )
    if variant == "control":
        if control is None:
            raise ValueError("control: the control geometry needs {perturbation_mm, seed}")
        return control_geometry(float(control["perturbation_mm"]), int(control["seed"]))
    if variant == "custom":
        joints = cfg["joints"]
        a = sp.Matrix([[_exact_number(float(v)) for v in row] for row in joints["a"]])
        b = sp.Matrix([[_exact_number(float(v)) for v in row] for row in joints["b"]])
        return ExactGeometry(str(cfg.get("name", "custom")), a, b, (), (), {}, load_geometry(cfg))
    raise ValueError(f"geometry variant must be paper_table, paper_formula, control or custom; got {variant!r}")


def control_geometry(perturbation_mm: float, seed: int) -> ExactGeometry:
    """A generic control: the Sec. 4.1 table with every joint coordinate moved by a seeded
    rational amount in ``[-perturbation_mm, perturbation_mm]`` (steps of 0.1 mm), breaking all
    symmetries of the layout. It shows the degrees and term counts of a non-degenerate design."""
    if not perturbation_mm > 0:
        raise ValueError(f"perturbation_mm must be positive; got {perturbation_mm}")
    rng = np.random.default_rng(seed)
    k = max(1, int(round(perturbation_mm * 10)))
    a0, b0 = paper_table_joints_exact()
    da = rng.integers(-k, k + 1, size=(6, 3))
    db = rng.integers(-k, k + 1, size=(6, 3))
    a = a0 + sp.Matrix(6, 3, [sp.Rational(int(v), 10) for v in da.ravel()])
    b = b0 + sp.Matrix(6, 3, [sp.Rational(int(v), 10) for v in db.ravel()])
    g = load_geometry(
        {
            "variant": "custom",
            "name": "control",
            "joints": {"a": np.array(a.tolist(), dtype=float).tolist(), "b": np.array(b.tolist(), dtype=float).tolist()},
        }
    )
    return ExactGeometry("control", a, b, (), (), {}, g)


def rational_unit_quaternion(q: ArrayLike, max_denominator: int = 10**6) -> tuple[sp.Rational, ...]:
    r"""An exactly unit rational quaternion near ``q = (q1, q2, q3, q0)`` (vector part first).

    Parameters
    ----------
    q : array_like, shape (4,)
        Unit quaternion, scalar last; the sign is fixed so that ``q0 >= 0``.
    max_denominator : int
        Largest denominator of the stereographic coordinates.

    Returns
    -------
    tuple of 4 sympy.Rational
        ``(q1, q2, q3, q0)`` with ``q1^2 + q2^2 + q3^2 + q0^2 = 1`` exactly.

    Notes
    -----
    Stereographic projection from ``-1``: ``t = v / (1 + q_0)`` is rounded to rationals and mapped back,

    .. math:: q = \left(\frac{2t}{1 + |t|^2}, \frac{1 - |t|^2}{1 + |t|^2}\right).
    """
    q = np.asarray(q, dtype=float)
    if q.shape != (4,) or not np.all(np.isfinite(q)) or abs(np.linalg.norm(q) - 1) > 1e-9:
        raise ValueError(f"q must be a finite unit quaternion (q1, q2, q3, q0); got {q.tolist()}")
    if q[3] < 0:
        q = -q
    t = [sp.Rational(Fraction(float(v) / (1.0 + q[3])).limit_denominator(max_denominator)) for v in q[:3]]
    n2 = sum(v * v for v in t)
    return tuple([2 * v / (1 + n2) for v in t] + [(1 - n2) / (1 + n2)])


# ---------------------------------------------------------------------------------------------
# numeric Jacobians
# ---------------------------------------------------------------------------------------------
def dq_jacobian(geometry: Geometry, x: ArrayLike) -> FloatArray:
    r"""``J_x^q`` of Eq. 47 at dual quaternions ``x`` (rows ``x^T Q_i``), batched.

    Parameters
    ----------
    geometry : Geometry
    x : array_like, shape (..., 8)
        ``(q_r1, q_r2, q_r3, q_r0, q_d1, q_d2, q_d3, q_d0)``, vector parts first.

    Returns
    -------
    ndarray, shape (..., 8, 8)

    Notes
    -----
    .. math:: J_x^q = (x^T Q_1, \dots, x^T Q_8)

    References
    ----------
    Zheng et al. (2023), Eqs. 35, 47.
    """
    Q, _ = quadratic_system(geometry, geometry.nominal_leg_lengths())
    return dq_rows_jacobian(Q, x)


def dual_quaternions(P: ArrayLike, q_r: ArrayLike) -> FloatArray:
    """``x = (q_r, P q_r / 2)`` (project sign, vector parts first) for positions ``P`` (..., 3) mm
    and quaternions ``q_r`` (..., 4), broadcast together."""
    P = np.asarray(P, dtype=float)
    q = np.asarray(q_r, dtype=float)
    shape = np.broadcast_shapes(P.shape[:-1], q.shape[:-1])
    P = np.broadcast_to(P, shape + (3,))
    q = np.broadcast_to(q, shape + (4,))
    pv, q0, qv = P, q[..., 3:], q[..., :3]
    vec = q0 * pv + np.cross(pv, qv)
    sca = -np.sum(pv * qv, axis=-1, keepdims=True)
    return np.concatenate([q, 0.5 * vec, 0.5 * sca], axis=-1)


def line_jacobian_batch(geometry: Geometry, P: ArrayLike, R: ArrayLike, normalised: bool = True) -> FloatArray:
    r"""Classical 6 x 6 line Jacobian of the legs, batched over poses.

    Parameters
    ----------
    geometry : Geometry
    P : array_like, shape (..., 3)
        Positions, mm.
    R : array_like, shape (..., 3, 3)
        Rotations, platform to base.
    normalised : bool
        Rows ``(e_i, (R a_i) x e_i)`` if True, else ``(w_i, (R a_i) x w_i)``, ``w_i = P + R a_i - b_i``.

    Returns
    -------
    ndarray, shape (..., 6, 6)

    Notes
    -----
    .. math:: \dot l = J^{(e)} \begin{bmatrix} v \\ \omega \end{bmatrix}, \quad
        J^{(e)}_i = (e_i^T, ((R a_i) \times e_i)^T)

    Same as :func:`isolator.stiffness.line_jacobian` for one pose.
    """
    P = np.asarray(P, dtype=float)
    R = np.asarray(R, dtype=float)
    Ra = np.einsum("...jk,ik->...ij", R, geometry.a)
    w = P[..., None, :] + Ra - geometry.b
    if normalised:
        w = w / np.linalg.norm(w, axis=-1, keepdims=True)
    return np.concatenate([w, np.cross(Ra, w)], axis=-1)


def condition_numbers(geometry: Geometry, P: ArrayLike, R: ArrayLike) -> tuple[FloatArray, FloatArray]:
    """2-norm condition number and smallest singular value of the normalised line Jacobian.

    Returns ``(cond, sigma_min)``, each shaped like the batch of poses; ``cond = inf`` where
    ``sigma_min == 0``."""
    s = np.linalg.svd(line_jacobian_batch(geometry, P, R, True), compute_uv=False)
    with np.errstate(divide="ignore"):
        cond = np.where(s[..., -1] > 0, s[..., 0] / np.where(s[..., -1] > 0, s[..., -1], 1.0), np.inf)
    return cond, s[..., -1]


# ---------------------------------------------------------------------------------------------
# exact Jacobians and determinants
# ---------------------------------------------------------------------------------------------
def _qmul(p: Sequence[Any], r: Sequence[Any]) -> list[Any]:
    pv = sp.Matrix(p[:3])
    rv = sp.Matrix(r[:3])
    v = p[3] * rv + r[3] * pv + pv.cross(rv)
    return [v[0], v[1], v[2], p[3] * r[3] - pv.dot(rv)]


@lru_cache(maxsize=16)
def _exact_q_cached(key: tuple) -> list[sp.Matrix]:
    a = sp.Matrix(6, 3, list(key[0]))
    b = sp.Matrix(6, 3, list(key[1]))
    return symbolic_quadratic_system(a, b, lengths=[sp.Integer(1)] * 6)[0]


def _exact_q(eg: ExactGeometry) -> list[sp.Matrix]:
    return _exact_q_cached((tuple(eg.a), tuple(eg.b)))


def dq_jacobian_exact(eg: ExactGeometry, q_r: Sequence[Any], P: Sequence[Any]) -> sp.Matrix:
    r"""Exact ``J_x^q`` (Eq. 47) at ``x = (q_r, P q_r / 2)`` (Eq. 48 with the project sign).

    Parameters
    ----------
    eg : ExactGeometry
    q_r : sequence of 4 sympy expressions
        ``(q_r1, q_r2, q_r3, q_r0)``, numbers or symbols.
    P : sequence of 3 sympy expressions
        ``(P_x, P_y, P_z)`` in mm, numbers or symbols.

    Returns
    -------
    sympy.Matrix, shape (8, 8)

    Notes
    -----
    .. math:: J_x^q = (x^T Q_1, \dots, x^T Q_8), \quad q_d = \tfrac12 [P, 0]\, q_r

    References
    ----------
    Zheng et al. (2023), Eqs. 47, 48.
    """
    Q = _exact_q(eg)
    qd = [sp.Rational(1, 2) * c for c in _qmul([P[0], P[1], P[2], 0], list(q_r))]
    x = sp.Matrix(list(q_r) + qd)
    return sp.Matrix([list(x.T * Q[i]) for i in range(8)])


def line_jacobian_exact(eg: ExactGeometry, q_r: Sequence[Any], P: Sequence[Any]) -> sp.Matrix:
    r"""Exact homogeneous line Jacobian: rows ``(w_i, b_i x w_i)`` with
    ``w_i = |q|^2 (P - b_i) + q a_i q*`` (``= |q|^2`` times the unnormalised rows for unit ``q``).

    Notes
    -----
    .. math:: w_i = |q|^2 (P - b_i) + q [a_i, 0] q^*, \qquad m_i = b_i \times w_i

    For unit ``q`` its determinant equals ``det`` of the unnormalised line Jacobian at the pose
    ``(P, R(q))`` (the moment about the base origin differs from the moment about ``P`` by a
    unimodular column operation).
    """
    q = list(q_r)
    n2 = sum(c * c for c in q)
    qc = [-q[0], -q[1], -q[2], q[3]]
    rows = []
    for i in range(6):
        ai = [eg.a[i, 0], eg.a[i, 1], eg.a[i, 2], 0]
        ra = _qmul(_qmul(q, ai), qc)[:3]
        w = sp.Matrix([n2 * (P[k] - eg.b[i, k]) + ra[k] for k in range(3)])
        m = sp.Matrix(eg.b.row(i)).reshape(3, 1).cross(w)
        rows.append(list(w) + list(m))
    return sp.Matrix(rows)


def _groebner(eg: ExactGeometry) -> Any:
    if not eg.relations:
        return None
    return _groebner_cached(tuple(eg.relations), tuple(eg.extra_gens))


@lru_cache(maxsize=8)
def _groebner_cached(relations: tuple, gens: tuple) -> Any:
    return sp.groebner(list(relations), *gens, order="lex", domain=sp.QQ)


def exact_determinant(M: sp.Matrix, gens: Sequence[sp.Symbol], eg: ExactGeometry) -> sp.Poly:
    r"""Exact determinant of a polynomial matrix, reduced modulo the geometry's relations.

    The matrix is converted to a :class:`~sympy.polys.matrices.DomainMatrix` over
    ``QQ[extra_gens, gens]`` and its determinant computed there (fraction-free, exact); the result
    is reduced modulo the Groebner basis ``eg.relations`` (``sqrt3**2 = 3``,
    ``cos^2 + sin^2 = 1``) and returned as a :class:`sympy.Poly` in ``gens`` whose coefficients
    are polynomials in the extra generators (plain Rationals for rational joints).

    Parameters
    ----------
    M : sympy.Matrix, square
    gens : sequence of sympy.Symbol
        Variables of the result.
    eg : ExactGeometry

    Returns
    -------
    sympy.Poly
    """
    allgens = tuple(eg.extra_gens) + tuple(gens)
    ring = sp.QQ[allgens] if allgens else sp.QQ
    n = M.shape[0]
    dm = DomainMatrix.from_list_sympy(n, n, M.tolist()).convert_to(ring)
    d = dm.det()
    expr = ring.to_sympy(d)
    G = _groebner(eg)
    if G is not None and not d == ring.zero:
        expr = sp.expand(sp.reduced(expr, list(G.exprs), *allgens, order="lex")[1])
    if not gens:
        return sp.Poly(expr, sp.Dummy("c"))
    dom = sp.QQ[tuple(eg.extra_gens)] if eg.extra_gens else sp.QQ
    return sp.Poly(expr, *gens, domain=dom)


# ---------------------------------------------------------------------------------------------
# locus polynomials (Eqs. 49, 50)
# ---------------------------------------------------------------------------------------------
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
    """
    a, b = eg.a, eg.b

    G = _groebner(eg)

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
    t0 = time.perf_counter()
    poly = exact_determinant(dq_jacobian_exact(eg, q, P_SYMBOLS), P_SYMBOLS, eg)
    lp = LocusPolynomial(case, eg.name, "position", q, poly)
    _factorise(lp)
    if verify:
        lp.relation_verified = verify_det_relation(lp, eg)
    lp.seconds = time.perf_counter() - t0
    return lp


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
    Pe = tuple(_exact_number(v) for v in P)
    t0 = time.perf_counter()
    poly = exact_determinant(dq_jacobian_exact(eg, Q_SYMBOLS, Pe), Q_SYMBOLS, eg)
    lp = LocusPolynomial(case, eg.name, "orientation", Pe, poly)
    _factorise(lp)
    if verify:
        lp.relation_verified = verify_det_relation(lp, eg)
    lp.seconds = time.perf_counter() - t0
    return lp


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


_MODES = ("position", "rotvec_deg", "quaternion_vector")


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
    """
    import numba

    if mode not in _MODES:
        raise ValueError(f"mode must be one of {', '.join(_MODES)}; got {mode!r}")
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


def quaternion_from_rotvec_deg(phi_deg: ArrayLike) -> FloatArray:
    r"""Unit quaternion ``(q1, q2, q3, q0)`` (scalar last) of rotation vectors in degrees.

    .. math:: q = (\sin(|\phi|/2)\, \hat\phi, \cos(|\phi|/2))
    """
    phi = np.radians(np.asarray(phi_deg, dtype=float))
    th = np.linalg.norm(phi, axis=-1, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        s = np.where(th > 1e-12, np.sin(th / 2) / np.where(th > 1e-12, th, 1.0), 0.5)
    return np.concatenate([phi * s, np.cos(th / 2)], axis=-1)


def _grid_to_variables(mode: str, X: FloatArray) -> FloatArray:
    if mode == "position":
        return X
    if mode == "rotvec_deg":
        return quaternion_from_rotvec_deg(X)
    r2 = 1.0 - np.sum(X * X, axis=-1, keepdims=True)
    return np.concatenate([X, np.sqrt(np.where(r2 >= 0, r2, np.nan))], axis=-1)


def grid_axes(box: Mapping[str, Sequence[float]] | Sequence[Sequence[float]], resolution: int) -> list[FloatArray]:
    """Three axes ``linspace(lo, hi, resolution)`` of a box ``{x: [lo, hi], y: ..., z: ...}``."""
    if resolution < 2:
        raise ValueError(f"resolution must be at least 2; got {resolution}")
    items = [box[k] for k in ("x", "y", "z")] if isinstance(box, Mapping) else list(box)
    return [np.linspace(float(lo), float(hi), int(resolution)) for lo, hi in items]


def _direct_det(geometry: Geometry, kind: str, fixed: Sequence[float], V: FloatArray) -> FloatArray:
    """Direct 8 x 8 determinants of J_x^q at the variables V (positions or quaternions)."""
    if kind == "position":
        x = dual_quaternions(V, np.asarray(fixed, dtype=float))
    else:
        x = dual_quaternions(np.asarray(fixed, dtype=float), V)
    return np.linalg.det(dq_jacobian(geometry, x))


def sample_surface(
    poly_json: Mapping[str, Any],
    geometry: Geometry,
    box: Mapping[str, Sequence[float]],
    resolution: int,
    mode: str,
    check_points: int = 200,
    seed: int = 0,
) -> dict[str, Any]:
    """Evaluate a locus on a grid, check it against direct determinants, extract its zero set.

    Parameters
    ----------
    poly_json : mapping
        A polynomial from :func:`polynomial_to_json`.
    geometry : Geometry
        Same joints in floating point (for the direct determinants).
    box : mapping
        ``{x: [lo, hi], y: ..., z: ...}``: mm for ``position``, degrees of the rotation vector for
        ``rotvec_deg``, quaternion-vector coordinates for ``quaternion_vector``.
    resolution : int
        Grid points per axis.
    mode : str
        See :func:`compile_grid_evaluator`.
    check_points : int
        Random grid points compared with ``numpy.linalg.det`` of ``J_x^q``.
    seed : int

    Returns
    -------
    dict
        Arrays and metadata for ``surface_<case>.npz``: ``status`` (``surface``,
        ``identically_zero``, ``no_real_zero_in_box``), ``vertices`` (n, 3) in the box units,
        ``faces`` (m, 3), ``axes``, ``check_max_rel_error``, ``eval_seconds``, ``points_per_second``.
    """
    axes = grid_axes(box, resolution)
    meta: dict[str, Any] = {
        "case": poly_json["case"],
        "geometry": poly_json["geometry"],
        "kind": poly_json["kind"],
        "mode": mode,
        "fixed": np.asarray(poly_json["fixed_float"], dtype=float),
        "axis_x": axes[0],
        "axis_y": axes[1],
        "axis_z": axes[2],
        "units": "mm" if mode == "position" else ("deg (rotation vector)" if mode == "rotvec_deg" else "quaternion vector part"),
        "level": 0.0,
    }
    empty = {"vertices": np.zeros((0, 3)), "faces": np.zeros((0, 3), dtype=np.int64)}
    if poly_json["identically_zero"]:
        return {**meta, **empty, "status": "identically_zero", "check_max_rel_error": np.nan, "eval_seconds": 0.0,
                "points_per_second": np.nan, "note": "det(J_x^q) vanishes identically: every point of the box is singular"}
    e, c = polynomial_from_json(poly_json)
    f = compile_grid_evaluator(e, c, mode)
    f(axes[0][:2], axes[1][:2], axes[2][:2])  # compile
    t0 = time.perf_counter()
    vals = f(*axes)
    dt = time.perf_counter() - t0
    rng = np.random.default_rng(seed)
    idx = np.column_stack([rng.integers(0, resolution, check_points) for _ in range(3)])
    Xc = np.column_stack([axes[k][idx[:, k]] for k in range(3)])
    V = _grid_to_variables(mode, Xc)
    ok = np.all(np.isfinite(V), axis=1)
    direct = _direct_det(geometry, poly_json["kind"], poly_json["fixed_float"], V[ok])
    fast = vals[idx[ok, 0], idx[ok, 1], idx[ok, 2]]
    scale = evaluate_polynomial(e, c, V[ok], absolute=True)
    rel = float(np.max(np.abs(fast - direct) / np.maximum(scale, 1e-300))) if ok.any() else np.nan
    meta.update({"check_max_rel_error": rel, "eval_seconds": dt, "points_per_second": vals.size / dt})
    verts, faces, status = extract_surface(vals, axes)
    note = {
        "surface": "zero level set by marching cubes",
        "no_real_zero_in_box": "det(J_x^q) keeps one sign on the grid: no real zero set in the box at this resolution",
    }[status]
    return {**meta, "vertices": verts, "faces": faces, "status": status, "note": note}


def extract_surface(values: ArrayLike, axes: Sequence[ArrayLike], level: float = 0.0) -> tuple[FloatArray, NDArray[np.int64], str]:
    """Zero level set of sampled values by ``skimage.measure.marching_cubes``.

    Returns ``(vertices in axis units, faces, status)``; status ``no_real_zero_in_box`` (empty
    arrays) when the finite values do not change sign across ``level``.
    """
    from skimage.measure import marching_cubes

    v = np.asarray(values, dtype=float)
    finite = np.isfinite(v)
    if not finite.any() or not (np.nanmin(v[finite]) < level < np.nanmax(v[finite])):
        return np.zeros((0, 3)), np.zeros((0, 3), dtype=np.int64), "no_real_zero_in_box"
    scale = np.nanmax(np.abs(v[finite]))
    vv = np.where(finite, v / scale, np.nanmax(v[finite]) / scale)
    spacing = tuple(float(a[1] - a[0]) for a in axes)
    verts, faces, _, _ = marching_cubes(vv, level=level / scale, spacing=spacing, allow_degenerate=False)
    verts = verts + np.array([float(a[0]) for a in axes])
    return verts, faces.astype(np.int64), "surface"


# ---------------------------------------------------------------------------------------------
# conditioning and exact determinants at random poses
# ---------------------------------------------------------------------------------------------
def _random_rotations(rng: np.random.Generator, n: int, max_deg: float) -> FloatArray:
    phi = rng.uniform(-max_deg, max_deg, size=(n, 3))
    return rotation_from_quaternion(quaternion_from_rotvec_deg(phi))


def _slerp_identity(q: FloatArray, s: FloatArray) -> FloatArray:
    q = q / np.linalg.norm(q)
    if q[3] < 0:
        q = -q
    ang = 2 * math.acos(min(1.0, q[3]))
    axis = q[:3] / max(np.linalg.norm(q[:3]), 1e-300)
    return quaternion_from_rotvec_deg(np.outer(s, axis) * math.degrees(ang))


def conditioning_table(
    geometries: Sequence[Geometry],
    test_pose: Mapping[str, Sequence[float]],
    samples: int,
    workspace_mm: float,
    workspace_deg: float,
    path_points: int,
    deltas_mm: Sequence[float],
    seed: int,
) -> pd.DataFrame:
    r"""Condition numbers of the normalised line Jacobian for each geometry.

    Rows (``analysis``):

    * ``nominal``: ``P = (0, 0, h)``, ``R = I``;
    * ``workspace``: ``samples`` random poses, ``P`` within ``+-workspace_mm`` of nominal and rotation
      vector within ``+-workspace_deg`` (parameter = sample index);
    * ``path``: from the untwisted orientation to the test orientation along the geodesic at the
      test position (parameter = fraction ``s`` in [0, 1]);
    * ``perturbation``: every joint coordinate moved by ``+-delta`` (seeded signs) at the nominal
      pose and at the test pose (parameter = delta in mm).

    Returns
    -------
    pandas.DataFrame
        Columns ``geometry, analysis, pose, parameter, cond, sigma_min``.
    """
    rng = np.random.default_rng(seed)
    Pt = np.asarray(test_pose["P"], dtype=float)
    Rt = rotation_from_euler(test_pose["euler_deg"], degrees=True)
    qt = quaternion_from_rotation(Rt)
    rows = []
    dP = rng.uniform(-workspace_mm, workspace_mm, size=(samples, 3))
    Rw = _random_rotations(rng, samples, workspace_deg)
    signs_a = rng.choice([-1.0, 1.0], size=(6, 3))
    signs_b = rng.choice([-1.0, 1.0], size=(6, 3))
    s = np.linspace(0.0, 1.0, path_points)
    Rp = rotation_from_quaternion(_slerp_identity(qt, s))
    for g in geometries:
        P0 = g.nominal_position
        c, sm = condition_numbers(g, P0, np.eye(3))
        rows.append((g.name, "nominal", "P=(0,0,h), R=I", 0.0, float(c), float(sm)))
        c, sm = condition_numbers(g, P0 + dP, Rw)
        rows += [(g.name, "workspace", "random", float(i), float(ci), float(si)) for i, (ci, si) in enumerate(zip(c, sm, strict=True))]
        c, sm = condition_numbers(g, np.broadcast_to(Pt, (path_points, 3)), Rp)
        rows += [(g.name, "path", "identity->test orientation at test position", float(si_), float(ci), float(mi))
                 for si_, ci, mi in zip(s, c, sm, strict=True)]
        for delta in deltas_mm:
            gp = Geometry(f"{g.name}+delta", g.a + delta * signs_a, g.b + delta * signs_b, g.h, g.u, g.d, g.s, g.theta_deg)
            for label, P, R in (("nominal", P0, np.eye(3)), ("test", Pt, Rt)):
                c, sm = condition_numbers(gp, P, R)
                rows.append((g.name, "perturbation", label, float(delta), float(c), float(sm)))
    return pd.DataFrame(rows, columns=["geometry", "analysis", "pose", "parameter", "cond", "sigma_min"])


def exact_random_determinants(eg: ExactGeometry, n: int, seed: int, workspace_mm: float = 10.0, max_denominator: int = 1000) -> pd.DataFrame:
    """Exact ``det J_line`` (and hence ``det J_x^q = 2^13 det J_line``) at random rational poses.

    Poses: ``P`` = nominal + rational offsets within ``+-workspace_mm``, ``q_r`` a random exactly
    unit rational quaternion (:func:`rational_unit_quaternion` of a uniform random rotation).

    Returns
    -------
    pandas.DataFrame
        ``geometry, index, P, q_r, det_line_exact_zero, det_line_float``.
    """
    rng = np.random.default_rng(seed)
    rows = []
    h = _exact_number(eg.numeric.h)
    for i in range(n):
        P = [sp.Rational(int(v), 10) for v in rng.integers(int(-10 * workspace_mm), int(10 * workspace_mm) + 1, 3)]
        P[2] += h
        qf = rng.normal(size=4)
        q = rational_unit_quaternion(qf / np.linalg.norm(qf), max_denominator)
        d = exact_determinant(line_jacobian_exact(eg, list(q), P), (), eg)
        val = d.as_expr()
        is_zero = sp.expand(val) == 0
        rows.append(
            {
                "geometry": eg.name,
                "index": i,
                "P": " ".join(str(v) for v in P),
                "q_r": " ".join(str(v) for v in q),
                "det_line_exact_zero": bool(is_zero),
                "det_line_float": 0.0 if is_zero else float(sp.N(val.subs(eg.values), 30)),
            }
        )
    return pd.DataFrame(rows)


# ---------------------------------------------------------------------------------------------
# distances to the singular set (Y3-Y5)
# ---------------------------------------------------------------------------------------------
_SINGULAR_COND = 1e12  # normalised line Jacobian this ill-conditioned is singular to rounding


def _fibonacci_sphere(n: int) -> FloatArray:
    k = np.arange(n) + 0.5
    z = 1 - 2 * k / n
    r = np.sqrt(1 - z * z)
    ph = math.pi * (3 - math.sqrt(5)) * k
    return np.column_stack([r * np.cos(ph), r * np.sin(ph), z])


def _det_line(geometry: Geometry, P: ArrayLike, R: ArrayLike) -> FloatArray:
    return np.linalg.det(line_jacobian_batch(geometry, P, R, normalised=False))


def position_margin(geometry: Geometry, R: ArrayLike, P0: ArrayLike, n_directions: int, t_max: float) -> float:
    r"""Distance (mm) from ``P0`` to the nearest singular position at orientation ``R``.

    At fixed ``R`` the locus is :math:`\det J_{line}(P) = 0`, a polynomial of degree at most 3 in
    ``P`` (module Notes); along each ray ``P0 + t u`` it is a cubic in ``t`` recovered exactly (up
    to rounding) from 7 Chebyshev samples on ``[0, t_max]``; the distance is the smallest real
    root over ``n_directions`` Fibonacci directions (``0`` if ``P0`` itself is singular to
    rounding, i.e. its normalised line Jacobian has condition number above 1e12; ``inf`` if no
    root lies within ``t_max``).
    """
    R = np.asarray(R, dtype=float)
    P0 = np.asarray(P0, dtype=float)
    U = _fibonacci_sphere(n_directions)
    nodes = 0.5 * t_max * (1 - np.cos(np.pi * (np.arange(7) + 0.5) / 7))
    P = P0 + nodes[None, :, None] * U[:, None, :]
    vals = _det_line(geometry, P, R)
    scale = np.max(np.abs(vals)) if np.any(vals) else 0.0
    if scale == 0.0:
        return 0.0
    if condition_numbers(geometry, P0, R)[0] > _SINGULAR_COND:
        return 0.0
    best = np.inf
    V = np.vander(nodes / t_max, 4, increasing=True)
    coef, *_ = np.linalg.lstsq(V, vals.T / scale, rcond=None)
    for k in range(U.shape[0]):
        r = np.roots(coef[::-1, k])
        r = r[(np.abs(r.imag) < 1e-9) & (r.real > 0) & (r.real <= 1)].real
        if r.size:
            best = min(best, float(r.min()) * t_max)
    return best


def rotation_margin(geometry: Geometry, P0: ArrayLike, R: ArrayLike, n_directions: int, psi_max_deg: float, steps: int = 181) -> float:
    r"""Rotation angle (degrees) from ``R`` to the nearest singular orientation at position ``P0``.

    Along each geodesic ``exp(psi u) R`` (``u`` one of ``n_directions`` Fibonacci axes,
    ``psi`` in ``[0, psi_max_deg]`` on ``steps`` samples) the first sign change of
    ``det J_line`` is located and refined by 30 bisections (all directions at once); ``0`` if
    ``R`` is singular to rounding (condition number above 1e12), ``inf`` if no sign change is found (tangential zeros are not
    detected, so the value is an upper bound of the true margin).
    """
    R = np.asarray(R, dtype=float)
    P0 = np.asarray(P0, dtype=float)
    U = _fibonacci_sphere(n_directions)
    psi = np.linspace(0.0, psi_max_deg, steps)

    def det_at(angles: FloatArray, axes: FloatArray) -> FloatArray:
        Rot = rotation_from_quaternion(quaternion_from_rotvec_deg(angles[..., None] * axes))
        return _det_line(geometry, P0, Rot @ R)

    vals = det_at(np.broadcast_to(psi, (n_directions, steps)), U[:, None, :])
    scale = np.max(np.abs(vals))
    if scale == 0.0 or condition_numbers(geometry, P0, R)[0] > _SINGULAR_COND:
        return 0.0
    change = np.sign(vals[:, 1:]) * np.sign(vals[:, :1]) <= 0
    hit = np.nonzero(change.any(axis=1))[0]
    if hit.size == 0:
        return math.inf
    j = np.argmax(change[hit], axis=1)
    lo, hi = psi[j], psi[j + 1]
    s0 = np.sign(vals[hit, 0])
    for _ in range(30):
        mid = 0.5 * (lo + hi)
        same = np.sign(det_at(mid, U[hit])) == s0
        lo = np.where(same, mid, lo)
        hi = np.where(same, hi, mid)
    return float(np.min(0.5 * (lo + hi)))


def margins_table(
    geometries: Sequence[Geometry],
    directions_euler_deg: Mapping[str, Sequence[float]],
    magnitudes_deg: Sequence[float],
    n_directions: int,
    position_max_mm: float,
    rotation_max_deg: float,
) -> pd.DataFrame:
    """Distances from the nominal position to the singular set versus orientation magnitude.

    For each geometry, each named orientation direction (the rotation axis of an Euler-angle
    triple, e.g. the test orientation) and each magnitude ``m`` (rotation angle about that axis,
    degrees): the position margin (mm) at ``R(m)`` and the rotation margin (degrees) at the
    nominal position ``(0, 0, h)``, plus the condition number there.
    """
    rows = []
    for g in geometries:
        P0 = g.nominal_position
        for name, eul in directions_euler_deg.items():
            q = quaternion_from_rotation(rotation_from_euler(eul, degrees=True))
            ang = 2 * math.degrees(math.acos(min(1.0, abs(q[3]))))
            axis = np.sign(q[3] or 1.0) * q[:3] / max(np.linalg.norm(q[:3]), 1e-300)
            for m in magnitudes_deg:
                R = rotation_from_quaternion(quaternion_from_rotvec_deg(axis * float(m)))
                cond, smin = condition_numbers(g, P0, R)
                rows.append(
                    {
                        "geometry": g.name,
                        "direction": name,
                        "direction_angle_deg": ang,
                        "magnitude_deg": float(m),
                        "position_margin_mm": position_margin(g, R, P0, n_directions, position_max_mm),
                        "rotation_margin_deg": rotation_margin(g, P0, R, n_directions, rotation_max_deg),
                        "cond_at_nominal_position": float(cond),
                        "sigma_min": float(smin),
                    }
                )
    return pd.DataFrame(rows)


# ---------------------------------------------------------------------------------------------
# verdicts
# ---------------------------------------------------------------------------------------------
def _describe_cases(summary: Mapping[str, Mapping[str, str]]) -> str:
    return "; ".join(f"{geo} {' / '.join(sorted(set(cases.values())))}" for geo, cases in summary.items())


def proportional_coordinates(eg: ExactGeometry) -> dict[str, str]:
    """In-plane coordinates ``c`` (x, y) in which ``b_ic = k a_ic`` with one exact ratio ``k`` for all six legs
    (legs with ``a_ic = b_ic = 0`` included), e.g. ``{"x": "157/61"}`` for the Sec. 4.1 table."""
    out = {}
    for j, name in enumerate("xy"):
        ratios = {sp.nsimplify(eg.b[i, j] / eg.a[i, j]) for i in range(6) if eg.a[i, j] != 0}
        zeros_ok = all(eg.b[i, j] == 0 for i in range(6) if eg.a[i, j] == 0)
        if len(ratios) == 1 and zeros_ok:
            out[name] = str(ratios.pop())
    return out


def singularity_verdicts(
    polys: pd.DataFrame,
    relation: Mapping[str, Any],
    conditioning: pd.DataFrame,
    margins: pd.DataFrame,
    exact_dets: pd.DataFrame,
    origin_values: pd.DataFrame,
    registry: Mapping[str, Any],
) -> list[Verdict]:
    """Decide J1 and Y1-Y5 from the stage's tables (all computed from the model).

    Parameters
    ----------
    polys : DataFrame
        ``polynomials.csv`` rows (:func:`polynomial_row`).
    relation : mapping
        Numeric check of the det relation at random poses: ``max_rel_error``, ``n``, ``factor``.
    conditioning, margins, exact_dets, origin_values : DataFrame
        :func:`conditioning_table`, :func:`margins_table`, :func:`exact_random_determinants` and the
        exact value of the Fig. 13 polynomials at the orientation origin.
    registry : mapping
        Claims registry (paper values).
    """
    proportional = proportional_coordinates(exact_geometry("paper_table"))
    pv1 = paper_value(registry, "Y1")
    pv2 = paper_value(registry, "Y2")
    art = "results/singularity/"
    out: list[Verdict] = []

    direct = polys[polys["route"].str.startswith("8x8")]
    all_verified = bool(len(direct)) and bool(direct["det_relation_verified"].all())
    # Eq. 47's J_l^q = 2 diag(l_1, ..., l_6, 0, 0), exactly, with symbolic lengths
    det_J_l = sp.diag(*[2 * sp.Symbol(f"l_{i}", positive=True) for i in range(1, 7)], 0, 0).det()
    relation_holds = all_verified and relation["max_rel_error"] < 1e-12
    out.append(
        Verdict(
            "J1",
            {
                "singular_iff": "det(J_x^q) = 0",
                "det_relation": "det(J_x^q) = 2^13 det(J_line) = 2^13 prod(l_i) det(J_line_normalised) on |q_r| = 1, q_r.q_d = 0",
                "relation_exact_all_cases": all_verified,
                "relation_numeric_max_rel_error": relation["max_rel_error"],
                "det_J_l_as_printed": str(det_J_l),
            },
            # the claim states det(J_l) != 0 as its premise; a false premise makes it not_reproduced
            "reproduced" if relation_holds and det_J_l != 0 else "not_reproduced",
            f"det(J_x^q) = 2^13 det of the unnormalised 6x6 line Jacobian exactly for all {len(direct)} directly expanded polynomials of polynomials.csv and to "
            f"{relation['max_rel_error']:.1e} of the Hadamard bound at {relation['n']} random poses per geometry, so det(J_x^q) = 0 is exactly the forward (type II) "
            "singularity (the constraint rows contribute the never-zero factor 4 + |P|^2, cancelled by the tangent basis); "
            f"but the claim's premise is false: det(J_l^q) of Eq. 47 as printed, 2 diag(l_1..l_6, 0, 0), is {det_J_l} exactly, not != 0 "
            "(only its 6x6 leg block is invertible), so the conclusion holds for another reason than the one stated "
            f"({art}polynomials.csv).",
        )
    )

    def rows(kind: str, geometry: str) -> pd.DataFrame:
        return polys[(polys["kind"] == kind) & (polys["geometry"] == geometry)]

    def summary(kind: str) -> dict[str, Any]:
        d = {}
        for geo in sorted(polys["geometry"].unique()):
            r = rows(kind, geo)
            d[geo] = {c: ("identically zero" if z else f"degree {g}, {t} terms") for c, g, t, z in
                      zip(r["case"], r["degree"], r["terms"], r["identically_zero"], strict=True)}
        return d

    pos = polys[polys["kind"] == "position"]
    max_deg = int(pos["degree"].max())
    out.append(
        Verdict(
            "Y1",
            {"degree_max": max_deg, "cases": summary("position")},
            "reproduced" if ((pos["degree"] == pv1["degree"]) & (pos["terms"] == pv1["terms"])).any() else "not_reproduced",
            f"Exact det(J_x^q) at each Fig. 12 orientation is of degree <= 3 in P (proved: three moments b_k x P are coplanar), "
            f"never {pv1['degree']} with {pv1['terms']} terms: {_describe_cases(summary('position'))}; a dense sextic in 3 "
            f"variables has {math.comb(pv1['degree'] + 3, 3)} monomials ({art}polynomials.csv).",
        )
    )

    ori = polys[polys["kind"] == "orientation"]
    out.append(
        Verdict(
            "Y2",
            {"degree_max": int(ori["degree"].max()), "cases": summary("orientation"),
             "structure": "homogeneous octic = |q_r|^2 * sextic (the factor |q_r|^2 is 1 on the unit sphere)"},
            "reproduced" if ((ori["degree"] == pv2["degree"]) & (ori["terms"] == pv2["terms"])).any() else "not_reproduced",
            "Exact det(J_x^q) with q_d = P q_r / 2 at each Fig. 13 position is homogeneous in q_r (no constant term, unlike "
            f"Eq. 50's f_164); factors {'; '.join(sorted(set(ori['factors'])))}; {_describe_cases(summary('orientation'))}; a dense "
            f"homogeneous octic in 4 variables has {math.comb(pv2['degree'] + 3, 3)} monomials ({art}polynomials.csv).",
        )
    )

    table_untwisted = polys[(polys["kind"] == "position") & (polys["case"] == "fig12a")]
    zero_a = {g: bool(z) for g, z in zip(table_untwisted["geometry"], table_untwisted["identically_zero"], strict=True)}
    nom = conditioning[conditioning["analysis"] == "nominal"]
    cond_nom = {g: float(c) for g, c in zip(nom["geometry"], nom["cond"], strict=True)}
    m0 = margins[margins["magnitude_deg"] == 0]
    pm0 = {g: float(v) for g, v in m0.groupby("geometry")["position_margin_mm"].min().items()}
    mm = margins.groupby(["geometry", "magnitude_deg"])[["position_margin_mm", "rotation_margin_deg"]].min().reset_index()
    curve = {g: {f"{m:g}": [round(p, 4), round(r, 4)] for m, p, r in zip(d["magnitude_deg"], d["position_margin_mm"], d["rotation_margin_deg"], strict=True)}
             for g, d in mm.groupby("geometry")}
    paper_geoms = [g for g in ("paper_table", "paper_formula") if g in cond_nom]
    nominal_singular = all(zero_a.get(g, False) for g in paper_geoms)
    out.append(
        Verdict(
            "Y3",
            {"nominal_pose_singular": {g: zero_a.get(g) for g in paper_geoms}, "cond_at_nominal": cond_nom,
             "position_margin_at_zero_orientation_mm": pm0, "margin_vs_magnitude_mm_deg": curve},
            "not_reproduced" if nominal_singular else "inconclusive",
            "With the paper's joints the untwisted platform is singular at every position (the Fig. 12a polynomial vanishes "
            "identically), so the nominal pose itself is singular and the distance to the singular set is 0 at zero orientation; "
            "the table geometry's margins versus orientation magnitude and the conditioning of the normalised line Jacobian "
            f"(cond {cond_nom.get('paper_table', float('nan')):.2e} at the nominal pose) are in {art}margins.csv and {art}conditioning.csv.",
        )
    )

    ov = origin_values
    singular_origin = {f"{c}/{g}": bool(z) for c, g, z in zip(ov["case"], ov["geometry"], ov["value_is_zero"], strict=True)}
    paper_origin = [v for k, v in singular_origin.items() if k.split("/")[1] in paper_geoms]
    out.append(
        Verdict(
            "Y4",
            {"orientation_origin_singular": singular_origin},
            "not_reproduced" if paper_origin and all(paper_origin) else ("reproduced" if paper_origin and not any(paper_origin) else "not_reproduced"),
            f"Exact value of each Fig. 13 polynomial at the orientation origin q_r = (0, 0, 0, 1): zero at "
            f"{sum(paper_origin)} of {len(paper_origin)} (position, paper geometry) pairs "
            f"({', '.join(k for k, v in singular_origin.items() if v)}); exactly proportional joint coordinates b = k a of the "
            f"Sec. 4.1 table: {proportional or 'none'} (such a coordinate makes the untwisted platform singular at every position) "
            f"({art}origin_values.csv).",
        )
    )

    formula_zero = bool(exact_dets.loc[exact_dets["geometry"] == "paper_formula", "det_line_exact_zero"].all()) if (exact_dets["geometry"] == "paper_formula").any() else None
    out.append(
        Verdict(
            "Y5",
            {"untwisted_locus": {g: ("identically zero: every position singular" if z else "surface") for g, z in zero_a.items()},
             "formula_architecture_singular": formula_zero},
            "not_reproduced" if nominal_singular else "inconclusive",
            "For the untwisted platform det(J_x^q) vanishes identically in (P_x, P_y, P_z) for both the Sec. 4.1 table and the "
            "Sec. 2.2 formulas (exact, fig12a in polynomials.csv), so there is no regular surface: the whole position space is "
            "singular (the formula geometry is singular at every pose, exact determinants at random rational poses in "
            f"{art}exact_dets.csv).",
        )
    )
    return out


# ---------------------------------------------------------------------------------------------
# benchmark
# ---------------------------------------------------------------------------------------------
def bench_grid_eval(poly_json: Mapping[str, Any], geometry: Geometry, box: Mapping[str, Sequence[float]], resolution: int,
                    mode: str, repeats: int = 3, det_points: int | None = None) -> dict[str, Any]:
    """Throughput of the compiled grid evaluator versus batched ``numpy.linalg.det`` of ``J_x^q``
    at the same grid points (same run).

    Returns a dict with ``points``, ``poly_points_per_second`` (best of ``repeats``),
    ``det_points_per_second`` (building ``J_x^q`` and its determinant) and their ratio.
    """
    axes = grid_axes(box, resolution)
    e, c = polynomial_from_json(poly_json)
    t0 = time.perf_counter()
    f = compile_grid_evaluator(e, c, mode)
    f(axes[0][:2], axes[1][:2], axes[2][:2])
    compile_s = time.perf_counter() - t0
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        vals = f(*axes)
        best = min(best, time.perf_counter() - t0)
    n = vals.size
    X = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    if det_points is not None:
        X = X[:det_points]
    t0 = time.perf_counter()
    V = _grid_to_variables(mode, X)
    d = _direct_det(geometry, poly_json["kind"], poly_json["fixed_float"], V)
    det_s = time.perf_counter() - t0
    import numba

    return {
        "case": poly_json["case"],
        "geometry": poly_json["geometry"],
        "mode": mode,
        "points": int(n),
        "threads": int(numba.get_num_threads()),
        "compile_seconds": compile_s,
        "poly_seconds": best,
        "poly_points_per_second": n / best,
        "det_points": int(X.shape[0]),
        "det_seconds": det_s,
        "det_points_per_second": X.shape[0] / det_s,
        "speedup": (n / best) / (X.shape[0] / det_s),
        "finite_det_values": int(np.isfinite(d).sum()),
    }


# ---------------------------------------------------------------------------------------------
# stage drivers (called by workflow/scripts/singularity_*.py)
# ---------------------------------------------------------------------------------------------
def fig12_quaternions(orientations_deg: Mapping[str, Sequence[float]], max_denominator: int) -> dict[str, tuple]:
    """Exact unit rational quaternions of the Fig. 12 orientations (Euler angles of Eq. 17, degrees)."""
    out = {}
    for name, eul in orientations_deg.items():
        q = quaternion_from_rotation(rotation_from_euler(np.asarray(eul, dtype=float), degrees=True))
        out[f"fig12{name}"] = rational_unit_quaternion(q, max_denominator)
    return out


def locus_cases(cfg: Mapping[str, Any]) -> list[tuple[str, str, tuple]]:
    """``(case, kind, fixed)`` for every Fig. 12 orientation and Fig. 13 position of the config."""
    cases = [(c, "position", q) for c, q in fig12_quaternions(cfg["fig12_orientations"], int(cfg["quaternion_max_denominator"])).items()]
    cases += [(f"fig13{n}", "orientation", tuple(P)) for n, P in cfg["fig13_positions"].items()]
    return cases


def polynomial_stage(cfg: Mapping[str, Any], geometry_cfg: Mapping[str, Any]) -> dict[str, Any]:
    """Exact locus polynomials of all cases and geometries (``singularity:`` config section).

    The Sec. 2.2 formula geometry is certified architecturally singular by
    :func:`similar_hexagon_certificate` (then every locus is the zero polynomial); the cases listed
    in ``formula_direct_cases`` are in addition computed by the exact 8 x 8 determinant.

    Returns
    -------
    dict
        ``rows`` (DataFrame for polynomials.csv), ``json`` (case id -> :func:`polynomial_to_json`),
        ``text`` (case id -> exact string), ``origin`` (DataFrame: Fig. 13 polynomials at
        ``q_r = (0, 0, 0, 1)``), ``certificates``.
    """
    rows, js, texts, origin, certs = [], {}, {}, [], {}
    direct = set(cfg.get("formula_direct_cases", []))
    for gname in cfg["geometries"]:
        spec = geometry_spec(gname, geometry_cfg)
        eg = exact_geometry(spec, control=cfg["control"])
        cert = similar_hexagon_certificate(eg)
        certs[eg.name] = cert
        certified = cert["applies"] and cert["factorisation_verified"] and cert["det_M_mu"] == "0"
        for case, kind, fixed in locus_cases(cfg):
            gens = P_SYMBOLS if kind == "position" else Q_SYMBOLS
            if certified and case not in direct:
                dom = sp.QQ[tuple(eg.extra_gens)] if eg.extra_gens else sp.QQ
                fx = tuple(fixed) if kind == "position" else tuple(_exact_number(v) for v in fixed)
                lp = LocusPolynomial(case, eg.name, kind, fx, sp.Poly(0, *gens, domain=dom),
                                     route="certificate: J_line^T = C(P,R) [mu(p_i)], det[mu(p_i)] = 0")
            elif kind == "position":
                lp = position_locus(eg, fixed, case)
            else:
                lp = orientation_locus(eg, fixed, case)
            if certified and case in direct:
                lp.route = "8x8 DomainMatrix det (and certificate)"
                if not lp.identically_zero:
                    raise AssertionError(f"{case}/{eg.name}: direct determinant contradicts the certificate")
            key = f"{case}_{eg.name}"
            rows.append(polynomial_row(lp))
            js[key] = polynomial_to_json(lp, eg)
            texts[key] = (f"# case {case}, geometry {eg.name}, kind {kind}, route {lp.route}\n"
                          f"# variables {' '.join(str(v) for v in gens)}; fixed {' '.join(str(v) for v in lp.fixed)}\n"
                          f"# q_d = P q_r / 2 (Eq. 48 with the project sign; Eq. 48 as printed gives g(-P))\n"
                          + sp.srepr(lp.poly.as_expr()) + "\n")
            if kind == "orientation":
                val = lp.poly.as_expr().subs({Q_SYMBOLS[0]: 0, Q_SYMBOLS[1]: 0, Q_SYMBOLS[2]: 0, Q_SYMBOLS[3]: 1})
                origin.append({"case": case, "geometry": eg.name, "P": " ".join(str(v) for v in lp.fixed),
                               "value_at_origin": str(sp.nsimplify(val)), "value_is_zero": bool(sp.expand(val) == 0)})
    return {"rows": pd.DataFrame(rows), "json": js, "text": texts, "origin": pd.DataFrame(origin), "certificates": certs}


def relation_check(geometries: Sequence[Geometry], n: int, seed: int) -> dict[str, Any]:
    """Numeric check of ``det J_x^q = 2^13 det J_line`` at ``n`` random poses per geometry.

    The error is ``|d8 - 2^13 d6| / H`` with ``H = prod_i |row_i|`` the Hadamard bound of the
    8 x 8 matrix (its rounding scale): the nearly singular table design and the exactly singular
    formula design make ``|d8|`` itself rounding-sized, so a ratio to ``|d8|`` is no test there
    (it is reported per geometry as ``median_rel_error``).
    """
    rng = np.random.default_rng(seed)
    worst = 0.0
    per = {}
    for g in geometries:
        P = g.nominal_position + rng.normal(0, 20, size=(n, 3))
        q = rng.normal(size=(n, 4))
        q /= np.linalg.norm(q, axis=1, keepdims=True)
        x = dual_quaternions(P, q)
        J8 = dq_jacobian(g, x)
        d8 = np.linalg.det(J8)
        d6 = np.linalg.det(line_jacobian_batch(g, P, rotation_from_quaternion(q), normalised=False))
        had = np.prod(np.linalg.norm(J8, axis=-1), axis=-1)
        diff = np.abs(d8 - DET_RELATION_FACTOR * d6)
        err = float(np.max(diff / had))
        per[g.name] = {"max_error_over_hadamard": err,
                       "median_rel_error": float(np.median(diff / np.maximum(np.abs(d8), 1e-300 + 1e-30 * had))),
                       "median_abs_det": float(np.median(np.abs(d8))), "median_hadamard": float(np.median(had))}
        worst = max(worst, err)
    return {"factor": DET_RELATION_FACTOR, "n": n, "max_rel_error": worst, "per_geometry": per,
            "scale": "max |det J_x^q - 2^13 det J_line| / prod_i |row_i(J_x^q)| (Hadamard bound, the rounding scale)"}


def geometry_spec(name: str, geometry_cfg: Mapping[str, Any]) -> dict[str, Any]:
    """The :func:`exact_geometry` spec of an entry of ``singularity.geometries``.

    ``paper_table`` and ``paper_formula`` take their dimensions from the ``geometry:`` config
    mapping; ``control`` is the generic control design; any other name must be the ``name`` of
    the ``geometry:`` mapping itself, a ``custom`` variant (e.g. the recommended layout of the
    design study, ``results/design/recommended.yaml``), whose joints are converted to Rationals.

    Raises
    ------
    ValueError
        A name that is neither a variant nor the name of the configured custom geometry.
    """
    if name in ("paper_table", "paper_formula"):
        return dict(geometry_cfg, variant=name)
    if name == "control":
        return {"variant": "control"}
    if geometry_cfg.get("variant") == "custom" and name in (geometry_cfg.get("name", "custom"), "custom"):
        return dict(geometry_cfg)
    raise ValueError(
        f"singularity geometry {name!r}: expected paper_table, paper_formula, control or the name of the "
        f"configured custom geometry ({geometry_cfg.get('name', 'custom')!r})"
    )


def numeric_geometries(cfg: Mapping[str, Any], geometry_cfg: Mapping[str, Any]) -> list[Geometry]:
    """Floating-point geometries of ``cfg['geometries']`` (joints as the exact ones)."""
    out = []
    for gname in cfg["geometries"]:
        spec = geometry_spec(gname, geometry_cfg)
        eg = exact_geometry(spec, control=cfg["control"])
        g = eg.numeric
        out.append(Geometry(eg.name, g.a, g.b, g.h, g.u, g.d, g.s, g.theta_deg))
    return out
