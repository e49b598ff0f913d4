"""Joint geometry of the isolator (Sec. 2.2 and Sec. 4.1 of the paper).

Frames: ``a_i`` are the platform (upper) spherical-joint centres in the moving frame O'-X'Y'Z',
``b_i`` the base (lower) centres in the static frame O-XYZ, both in millimetres, rows ``i = 1..6``.
The nominal pose places the platform origin at ``P = (0, 0, h)`` with ``R = I``.

Variants
--------
``paper_table``
    The joint table of Sec. 4.1 exactly as printed (0.1 mm).
``paper_formula``
    The Sec. 2.2 formulas evaluated from ``h, u, d, s, theta``; an exact sympy form is available
    from :func:`joints_from_formula_exact`.
``custom``
    Joints given explicitly (``a`` and ``b``, each 6 x 3).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import sympy as sp
from numpy.typing import NDArray

__all__ = [
    "Geometry",
    "PAPER_TABLE_A",
    "PAPER_TABLE_B",
    "PAPER_DIMENSIONS",
    "joints_from_formula",
    "joints_from_formula_exact",
    "paper_table_joints_exact",
    "initial_leg_length_printed",
    "load_geometry",
    "VARIANTS",
    "FAMILY_AXES_DEG",
    "layout_family",
    "paper_family_parameters",
]

# Sec. 4.1, as printed (mm).
PAPER_TABLE_A = (
    (0.0, -84.5, -5.0),
    (73.2, -42.2, -5.0),
    (73.2, 42.2, -5.0),
    (0.0, 84.5, -5.0),
    (-73.2, 42.2, -5.0),
    (-73.2, -42.2, -5.0),
)
PAPER_TABLE_B = (
    (0.0, -217.5, 5.0),
    (188.4, -108.8, 5.0),
    (188.4, 108.8, 5.0),
    (0.0, 217.5, 5.0),
    (-188.4, 108.8, 5.0),
    (-188.4, -108.8, 5.0),
)
# Sec. 4.1 installation dimensions (mm, degrees).
PAPER_DIMENSIONS: dict[str, float] = {"h": 100.0, "u": 77.0, "d": 225.0, "s": 9.0, "theta_deg": 34.0}

VARIANTS = ("paper_table", "paper_formula", "custom")

# Unit directions of the six joints about the z axis, as used by the Sec. 2.2 formulas:
# (x, y) multipliers of the radial distance.
_DIRS_EXACT = (
    (sp.Integer(0), sp.Integer(-1)),
    (sp.sqrt(3) / 2, -sp.Rational(1, 2)),
    (sp.sqrt(3) / 2, sp.Rational(1, 2)),
    (sp.Integer(0), sp.Integer(1)),
    (-sp.sqrt(3) / 2, sp.Rational(1, 2)),
    (-sp.sqrt(3) / 2, -sp.Rational(1, 2)),
)
_DIRS = np.array([[float(x), float(y)] for x, y in _DIRS_EXACT])


@dataclass(frozen=True)
class Geometry:
    """Joint coordinates and the installation envelope they come from.

    Attributes
    ----------
    name : str
        Variant name (``paper_table``, ``paper_formula``, ``custom``) or a user label.
    a : ndarray, shape (6, 3)
        Platform joint centres in the moving frame, mm.
    b : ndarray, shape (6, 3)
        Base joint centres in the static frame, mm.
    h, u, d, s, theta_deg : float
        Height, platform and base radii, joint offset (mm) and outrigger angle (degrees).
    """

    name: str
    a: NDArray[np.float64]
    b: NDArray[np.float64]
    h: float = PAPER_DIMENSIONS["h"]
    u: float = PAPER_DIMENSIONS["u"]
    d: float = PAPER_DIMENSIONS["d"]
    s: float = PAPER_DIMENSIONS["s"]
    theta_deg: float = PAPER_DIMENSIONS["theta_deg"]
    meta: dict[str, Any] = field(default_factory=dict, compare=False)

    def __post_init__(self) -> None:
        for label in ("a", "b"):
            arr = np.array(getattr(self, label), dtype=float)
            if arr.shape != (6, 3):
                raise ValueError(f"geometry joints '{label}' must have shape (6, 3); got {arr.shape}")
            if not np.all(np.isfinite(arr)):
                raise ValueError(f"geometry joints '{label}' contain NaN or inf")
            arr.setflags(write=False)
            object.__setattr__(self, label, arr)
        for label in ("h", "u", "d", "s"):
            val = float(getattr(self, label))
            if not (math.isfinite(val) and val > 0):
                raise ValueError(f"geometry '{label}' must be a positive finite length in mm; got {val}")
        if not (0.0 < float(self.theta_deg) < 90.0):
            raise ValueError(f"geometry 'theta_deg' must lie in (0, 90) degrees; got {self.theta_deg}")

    @property
    def nominal_position(self) -> NDArray[np.float64]:
        """Nominal platform position ``(0, 0, h)``, mm."""
        return np.array([0.0, 0.0, float(self.h)])

    def nominal_leg_lengths(self) -> NDArray[np.float64]:
        """Leg lengths at the nominal pose ``P = (0, 0, h)``, ``R = I`` (Eq. 46), mm."""
        return np.linalg.norm(self.nominal_position + self.a - self.b, axis=1)

    def as_config(self) -> dict[str, Any]:
        """A ``geometry:`` config mapping that reproduces this geometry as a ``custom`` variant."""
        return {
            "variant": "custom",
            "h": float(self.h),
            "u": float(self.u),
            "d": float(self.d),
            "s": float(self.s),
            "theta_deg": float(self.theta_deg),
            "joints": {"a": self.a.tolist(), "b": self.b.tolist()},
        }


def joints_from_formula(
    h: float, u: float, d: float, s: float, theta_deg: float
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    r"""Joint centres from the Sec. 2.2 formulas, in floating point.

    Parameters
    ----------
    h, u, d, s : float
        Height (unused by the formulas, kept for a uniform signature), platform and base
        centre-to-boundary distances and joint offset, mm.
    theta_deg : float
        Outrigger angle to the horizontal plane, degrees.

    Returns
    -------
    a, b : ndarray, shape (6, 3)
        Platform joints (moving frame) and base joints (static frame), mm.

    Notes
    -----
    .. math::
        a_i = [(u + s\cos\theta)\,c_i,\; -s\sin\theta], \qquad
        b_i = [(d - s\cos\theta)\,c_i,\; s\sin\theta]

    with :math:`c_i` the unit directions at -90, -30, 30, 90, 150, 210 degrees.

    References
    ----------
    Zheng et al. (2023), Sec. 2.2.
    """
    del h
    th = math.radians(theta_deg)
    ra = u + s * math.cos(th)
    rb = d - s * math.cos(th)
    a = np.column_stack([ra * _DIRS, np.full(6, -s * math.sin(th))])
    b = np.column_stack([rb * _DIRS, np.full(6, s * math.sin(th))])
    return a, b


def joints_from_formula_exact(
    h: Any = None, u: Any = 77, d: Any = 225, s: Any = 9, theta: Any = None
) -> tuple[sp.Matrix, sp.Matrix]:
    r"""Joint centres from the Sec. 2.2 formulas in exact sympy arithmetic.

    Parameters
    ----------
    h : ignored
        Kept for a uniform signature.
    u, d, s : int, Rational or sympy expression
        Lengths in mm (converted with ``sympy.nsimplify`` if float).
    theta : sympy expression, optional
        Outrigger angle **in radians** as a sympy expression (a symbol, or e.g. ``34*pi/180``).
        Default ``34*pi/180``.

    Returns
    -------
    a, b : sympy.Matrix, shape (6, 3)
        Exact joints with ``sqrt(3)``, ``cos(theta)``, ``sin(theta)`` kept symbolic.

    References
    ----------
    Zheng et al. (2023), Sec. 2.2.
    """
    del h
    if theta is None:
        theta = sp.Rational(34) * sp.pi / 180
    u, d, s = (sp.nsimplify(v) for v in (u, d, s))
    ra = u + s * sp.cos(theta)
    rb = d - s * sp.cos(theta)
    a = sp.Matrix([[ra * cx, ra * cy, -s * sp.sin(theta)] for cx, cy in _DIRS_EXACT])
    b = sp.Matrix([[rb * cx, rb * cy, s * sp.sin(theta)] for cx, cy in _DIRS_EXACT])
    return a, b


def paper_table_joints_exact() -> tuple[sp.Matrix, sp.Matrix]:
    """The Sec. 4.1 joint table as exact Rationals (the printed decimals, mm)."""

    def conv(rows: tuple[tuple[float, ...], ...]) -> sp.Matrix:
        return sp.Matrix([[sp.Rational(str(v)) for v in row] for row in rows])

    return conv(PAPER_TABLE_A), conv(PAPER_TABLE_B)


def initial_leg_length_printed(h: float, s: float, theta_deg: float) -> float:
    r"""Initial outrigger length exactly as printed in Sec. 2.2 and Sec. 4.1.

    Notes
    -----
    .. math:: l_i = h / \cos\theta - 2 s

    With the angle measured from the horizontal plane the vertical leg projection is
    :math:`h` only if the legs had zero joint offset, and the hypotenuse is :math:`h/\sin\theta`;
    the printed relation divides by :math:`\cos\theta`. Compare :meth:`Geometry.nominal_leg_lengths`.

    References
    ----------
    Zheng et al. (2023), Sec. 2.2, Sec. 4.1.
    """
    return h / math.cos(math.radians(theta_deg)) - 2.0 * s


def load_geometry(name_or_mapping: str | Mapping[str, Any] | Geometry = "paper_table") -> Geometry:
    """Build a :class:`Geometry` from a variant name or a ``geometry:`` config mapping.

    Parameters
    ----------
    name_or_mapping : str, mapping or Geometry
        ``"paper_table"``, ``"paper_formula"``, or a mapping with key ``variant`` (one of
        ``paper_table``, ``paper_formula``, ``custom``), optional dimensions ``h, u, d, s,
        theta_deg`` (defaults: the paper's), and for ``custom`` a ``joints`` mapping with ``a`` and
        ``b`` (6 x 3 each, mm).

    Returns
    -------
    Geometry

    Raises
    ------
    ValueError
        Unknown variant, missing or malformed joints, or invalid dimensions.
    """
    if isinstance(name_or_mapping, Geometry):
        return name_or_mapping
    if isinstance(name_or_mapping, str):
        cfg: dict[str, Any] = {"variant": name_or_mapping}
    elif isinstance(name_or_mapping, Mapping):
        cfg = dict(name_or_mapping)
    else:
        raise ValueError(
            f"geometry must be a variant name or a mapping; got {type(name_or_mapping).__name__}"
        )
    variant = cfg.get("variant", "paper_table")
    if variant not in VARIANTS:
        raise ValueError(f"geometry variant must be one of {', '.join(VARIANTS)}; got {variant!r}")
    dims = {k: float(cfg.get(k, v)) for k, v in PAPER_DIMENSIONS.items()}
    for k, v in dims.items():
        if not math.isfinite(v):
            raise ValueError(f"geometry '{k}' must be finite; got {v}")
    if dims["u"] >= dims["d"]:
        raise ValueError(f"geometry 'u' ({dims['u']}) must be smaller than 'd' ({dims['d']})")
    label = str(cfg.get("name", variant))
    if variant == "paper_table":
        return Geometry(label, np.array(PAPER_TABLE_A), np.array(PAPER_TABLE_B), **dims)
    if variant == "paper_formula":
        a, b = joints_from_formula(**dims)
        return Geometry(label, a, b, **dims)
    joints = cfg.get("joints")
    if not isinstance(joints, Mapping) or "a" not in joints or "b" not in joints:
        raise ValueError("geometry variant 'custom' needs joints: {a: 6x3, b: 6x3} in mm")
    try:
        a = np.array(joints["a"], dtype=float)
        b = np.array(joints["b"], dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"geometry joints must be numeric 6x3 arrays: {exc}") from None
    return Geometry(label, a, b, **dims)


# ---------------------------------------------------------------------------------------------
# parameterised joint layouts (issue 9)
# ---------------------------------------------------------------------------------------------

#: Angular positions (degrees, about +z from +x) of the three pair axes of :func:`layout_family`.
FAMILY_AXES_DEG = (-60.0, 60.0, 180.0)


def _finite_angle(value: float, name: str, lo: float, hi: float, lo_open: bool, hi_open: bool) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number of degrees; got {value!r}") from None
    if not math.isfinite(v):
        raise ValueError(f"{name} must be finite; got {v}")
    below = v <= lo if lo_open else v < lo
    above = v >= hi if hi_open else v > hi
    if below or above:
        lb, rb = ("(" if lo_open else "["), (")" if hi_open else "]")
        raise ValueError(f"{name} must lie in {lb}{lo:g}, {hi:g}{rb} degrees; got {v}")
    return v


def layout_family(
    h: float,
    u: float,
    d: float,
    s: float,
    theta_deg: float,
    alpha_deg: float,
    beta_deg: float,
    name: str = "family",
) -> Geometry:
    r"""Semi-regular 6-6 joint layout: joints in pairs about three axes 120 degrees apart.

    The installation envelope of Sec. 2.2 is kept (joint radii and heights); only the angular
    positions of the joints change. Leg ``i`` joins platform joint ``a_i`` to base joint ``b_i``.

    Parameters
    ----------
    h, u, d, s : float
        Height, platform and base centre-to-boundary distances and joint offset, mm (as
        :func:`joints_from_formula`). ``u < d`` is required.
    theta_deg : float
        Outrigger angle to the horizontal plane, degrees, in (0, 90).
    alpha_deg : float
        Half-angle between the two platform joints of a pair, degrees, in [0, 60].
    beta_deg : float
        Half-angle between the two base joints of a pair, degrees, in [0, 60].
    name : str
        Label stored in :attr:`Geometry.name`.

    Returns
    -------
    Geometry
        With ``meta = {"family": {"alpha_deg": ..., "beta_deg": ...}}``.

    Raises
    ------
    ValueError
        A non-finite or out-of-range angle (the message names the argument), ``u >= d``, or an
        invalid length (from :class:`Geometry`).

    Notes
    -----
    With pair axes :math:`\phi_k \in (-60^\circ, 60^\circ, 180^\circ)` (``FAMILY_AXES_DEG``),
    :math:`k = 0, 1, 2`, and :math:`\sigma = (-1, +1)` for the first and second joint of a pair,
    joint :math:`i = 2k + j + 1` (:math:`j = 0, 1`) is

    .. math::
        a_i = [(u + s\cos\theta)\,c(\phi_k + \sigma_j\alpha),\; -s\sin\theta], \qquad
        b_i = [(d - s\cos\theta)\,c(\phi_k + \sigma_j\beta),\; s\sin\theta]

    with :math:`c(\psi) = (\cos\psi, \sin\psi)`. Members:

    * ``alpha = beta = 30``: the six joints at -90, -30, 30, 90, 150, 210 degrees on both
      platform and base, in the order of Sec. 2.2, with every leg in a vertical plane through the
      z axis (radial legs). This is the paper's layout (:func:`paper_family_parameters`); it
      equals ``load_geometry("paper_formula")`` to rounding.
    * ``alpha = beta`` (any value): platform and base hexagons are similar and aligned and every
      leg is radial, so no leg has a moment about the z axis and the line Jacobian is singular
      at the nominal pose (rotation about z is unconstrained to first order).
    * ``beta = 60 - alpha`` with ``0 < alpha < 30``: the base joints form pairs of half-angle
      ``alpha`` about the axes rotated by 60 degrees (0, 120, 240), and the two legs from a
      platform pair run to two *different* base pairs. This is the usual semi-regular 6-6
      Gough-Stewart topology (short platform edges over long base edges, the shape of the cubic
      configuration and its relatives). Whether a member is exactly the cubic configuration
      (mutually orthogonal legs) also depends on ``h, u, d, s, theta``; this function does not
      impose it. ``alpha = 0`` makes the platform joints of a pair coincide (a 3-6 layout);
      ``beta = 0`` likewise on the base.
    * ``alpha`` and ``beta`` are offsets from shared axes, so ``alpha = 60`` (or ``beta = 60``)
      makes joints of neighbouring pairs coincide.

    References
    ----------
    Zheng et al. (2023), Sec. 2.2 (envelope formulas, joint order).
    """
    th = _finite_angle(theta_deg, "theta_deg", 0.0, 90.0, True, True)
    al = _finite_angle(alpha_deg, "alpha_deg", 0.0, 60.0, False, False)
    be = _finite_angle(beta_deg, "beta_deg", 0.0, 60.0, False, False)
    dims = {"h": h, "u": u, "d": d, "s": s}
    for k, v in dims.items():
        try:
            dims[k] = float(v)
        except (TypeError, ValueError):
            raise ValueError(f"{k} must be a length in mm; got {v!r}") from None
        if not (math.isfinite(dims[k]) and dims[k] > 0):
            raise ValueError(f"{k} must be a positive finite length in mm; got {dims[k]}")
    if dims["u"] >= dims["d"]:
        raise ValueError(f"u ({dims['u']}) must be smaller than d ({dims['d']})")
    t = math.radians(th)
    ra = dims["u"] + dims["s"] * math.cos(t)
    rb = dims["d"] - dims["s"] * math.cos(t)
    za = -dims["s"] * math.sin(t)
    zb = dims["s"] * math.sin(t)
    a_rows, b_rows = [], []
    for phi in FAMILY_AXES_DEG:
        for sign in (-1.0, 1.0):
            pa = math.radians(phi + sign * al)
            pb = math.radians(phi + sign * be)
            a_rows.append((ra * math.cos(pa), ra * math.sin(pa), za))
            b_rows.append((rb * math.cos(pb), rb * math.sin(pb), zb))
    return Geometry(
        str(name),
        np.array(a_rows),
        np.array(b_rows),
        theta_deg=th,
        meta={"family": {"alpha_deg": al, "beta_deg": be}},
        **dims,
    )


def paper_family_parameters() -> tuple[float, float]:
    """``(alpha_deg, beta_deg)`` of :func:`layout_family` that reproduce the Sec. 2.2 layout: ``(30, 30)``.

    References
    ----------
    Zheng et al. (2023), Sec. 2.2.
    """
    return 30.0, 30.0
