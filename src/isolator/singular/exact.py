r"""Exact geometries, exact Jacobians and exact determinants of the singularity analysis (Sec. 5, Eqs. 47-48).

Conventions (order of ``x``, the sign ``q_d = P q_r / 2``, Euler angles, units) are in ``docs/equations.md``.
Eq. 48 as printed is ``q_d = -P q_r / 2``; substituting it instead maps every polynomial ``g(P)`` to ``g(-P)``
(same degree, same number of terms). ``J_x^q`` (Eq. 47) has rows ``x^T Q_i``, ``Q_i`` the symmetric Hessians of
:func:`isolator.model.exact.symbolic_quadratic_system` (Eqs. 27, 31). The line Jacobian of the legs is
:func:`isolator.kinematics.line_jacobian`; its determinant does not depend on the reference point of the
moments (a unimodular column operation), so the exact work here uses the base origin (``m_i = b_i x w_i``).

The determinant relation
------------------------
On the unit dual quaternions (``|q_r| = 1``, ``q_r . q_d = 0``)

.. math:: \det J_x^q = 2^{13} \det J_{leg} = 2^{13} \Big(\prod_i l_i\Big) \det J_{unit} ,

with ``J_leg`` and ``J_unit`` the ``"leg"`` and ``"unit"`` row forms of the line Jacobian. Proof: take the
basis ``[T | N]`` of the tangent space (``T``: velocities of ``x`` under the twist ``(v, omega)``,
``qdot_r = omega q_r / 2``, ``qdot_d = (v q_r + P omega q_r / 2) / 2``) and of the normal space (``N``:
gradients ``(2 q_r, 0)`` and ``(q_d, q_r)`` of the constraints ``f_7, f_8``). Then ``J [T N]`` is block
triangular with blocks ``2 J_leg`` (``df_i/dt = 2 w_i . (v + omega x R a_i)``) and ``diag(4, 1 + |q_d|^2)``,
and ``det [T N] = (4 + |P|^2) / 128``, so ``det J = 2^6 det J_leg * 4 (1 + |P|^2 / 4) * 128 / (4 + |P|^2) =
2^13 det J_leg``. :func:`isolator.singular.locus.verify_det_relation` checks it exactly for each polynomial,
:func:`isolator.singular.margins.relation_check` at random poses.

Consequences used by :mod:`isolator.singular.locus` and :mod:`isolator.singular.margins`: at fixed
orientation the locus is a polynomial of degree at most 3 in ``P`` (only one row of the direction block
carries ``P`` after row differences, and any three moments ``b_k x P`` are orthogonal to ``P``);
``det J_x^q`` restricted to ``q_d = P q_r / 2`` is homogeneous of degree 8 in ``q_r`` and satisfies
``det J_x^q(q) |q|^4 = 2^13 det J_line^h(q)`` with ``R`` replaced by the homogeneous ``q v q*``.

References
----------
Zheng et al. (2023), Symmetry 15, 562, Sec. 5, Eqs. 47-48.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from fractions import Fraction
from functools import lru_cache
from typing import Any

import numpy as np
import sympy as sp
from numpy.typing import ArrayLike, NDArray
from sympy.polys.matrices import DomainMatrix

from ..geometry import PAPER_DIMENSIONS, Geometry, joints_from_formula_exact, load_geometry, paper_table_joints_exact
from ..model.exact import quaternion_multiply_exact, symbolic_quadratic_system
from ..model.quadratic import jacobian as dq_rows_jacobian
from ..model.quadratic import quadratic_system

FloatArray = NDArray[np.float64]

__all__ = [
    "DET_RELATION_FACTOR",
    "P_SYMBOLS",
    "Q_SYMBOLS",
    "ExactGeometry",
    "exact_number",
    "exact_geometry",
    "control_geometry",
    "rational_unit_quaternion",
    "dq_jacobian",
    "dual_quaternions",
    "dq_jacobian_exact",
    "line_jacobian_exact",
    "exact_determinant",
    "proportional_coordinates",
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


def exact_number(v: Any) -> sp.Rational:
    """An exact number: a float by its shortest decimal text (``0.1 -> 1/10``), anything else by ``sympy.nsimplify``."""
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
        a, b = joints_from_formula_exact(None, exact_number(dims["u"]), exact_number(dims["d"]), exact_number(dims["s"]), th)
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
        a = sp.Matrix([[exact_number(float(v)) for v in row] for row in joints["a"]])
        b = sp.Matrix([[exact_number(float(v)) for v in row] for row in joints["b"]])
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


# ---------------------------------------------------------------------------------------------
# J_x^q in floating point (Eq. 47)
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
    """``x = (q_r, P q_r / 2)`` (Eq. 48 with the project sign, vector parts first) for positions ``P`` (..., 3) mm
    and quaternions ``q_r`` (..., 4), broadcast together.

    References
    ----------
    Zheng et al. (2023), Eqs. 21, 48.
    """
    P = np.asarray(P, dtype=float)
    q = np.asarray(q_r, dtype=float)
    shape = np.broadcast_shapes(P.shape[:-1], q.shape[:-1])
    P = np.broadcast_to(P, shape + (3,))
    q = np.broadcast_to(q, shape + (4,))
    pv, q0, qv = P, q[..., 3:], q[..., :3]
    vec = q0 * pv + np.cross(pv, qv)
    sca = -np.sum(pv * qv, axis=-1, keepdims=True)
    return np.concatenate([q, 0.5 * vec, 0.5 * sca], axis=-1)


# ---------------------------------------------------------------------------------------------
# exact Jacobians and determinants
# ---------------------------------------------------------------------------------------------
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
    qd = [sp.Rational(1, 2) * c for c in quaternion_multiply_exact([P[0], P[1], P[2], 0], list(q_r))]
    x = sp.Matrix(list(q_r) + qd)
    return sp.Matrix([list(x.T * Q[i]) for i in range(8)])


def line_jacobian_exact(eg: ExactGeometry, q_r: Sequence[Any], P: Sequence[Any]) -> sp.Matrix:
    r"""Exact homogeneous line Jacobian: rows ``(w_i, b_i x w_i)`` with
    ``w_i = |q|^2 (P - b_i) + q a_i q*`` (``= |q|^2`` times the ``"leg"`` rows of
    :func:`isolator.kinematics.line_jacobian` for unit ``q``; Eqs. 19, 46).

    Notes
    -----
    .. math:: w_i = |q|^2 (P - b_i) + q [a_i, 0] q^*, \qquad m_i = b_i \times w_i

    For unit ``q`` its determinant equals ``det`` of the ``"leg"`` line Jacobian at the pose
    ``(P, R(q))`` (the moment about the base origin differs from the moment about ``P`` by a
    unimodular column operation).

    References
    ----------
    Zheng et al. (2023), Eqs. 19, 46, 47.
    """
    q = list(q_r)
    n2 = sum(c * c for c in q)
    qc = [-q[0], -q[1], -q[2], q[3]]
    rows = []
    for i in range(6):
        ai = [eg.a[i, 0], eg.a[i, 1], eg.a[i, 2], 0]
        ra = quaternion_multiply_exact(quaternion_multiply_exact(q, ai), qc)[:3]
        w = sp.Matrix([n2 * (P[k] - eg.b[i, k]) + ra[k] for k in range(3)])
        m = sp.Matrix(eg.b.row(i)).reshape(3, 1).cross(w)
        rows.append(list(w) + list(m))
    return sp.Matrix(rows)


def groebner_basis(eg: ExactGeometry) -> Any:
    """Lex Groebner basis of ``eg.relations`` over QQ in ``eg.extra_gens`` (cached), or ``None`` for rational joints."""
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
    G = groebner_basis(eg)
    if G is not None and not d == ring.zero:
        expr = sp.expand(sp.reduced(expr, list(G.exprs), *allgens, order="lex")[1])
    if not gens:
        return sp.Poly(expr, sp.Dummy("c"))
    dom = sp.QQ[tuple(eg.extra_gens)] if eg.extra_gens else sp.QQ
    return sp.Poly(expr, *gens, domain=dom)
