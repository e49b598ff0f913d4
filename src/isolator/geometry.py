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

Every :class:`Geometry` is checked on construction (:func:`check_joint_layout`): the six platform
joints, and the six base joints, must neither coincide pairwise nor lie on one line (or in one
point). :func:`load_geometry` is the one parser of geometry inputs (variant names, ``geometry:``
mappings, config overlays and YAML files); it rejects unknown keys.
"""

from __future__ import annotations

import copy
import math
import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .checks import check_array, check_keys

if TYPE_CHECKING:  # pragma: no cover
    import sympy as sp

__all__ = [
    "check_geometry",
    "Geometry",
    "PAPER_TABLE_A",
    "PAPER_TABLE_B",
    "PAPER_DIMENSIONS",
    "joints_from_formula",
    "joints_from_formula_exact",
    "paper_table_joints_exact",
    "initial_leg_length_printed",
    "load_geometry",
    "check_joint_layout",
    "JOINT_TOLERANCE_MM",
    "GEOMETRY_KEYS",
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
#: Keys of a ``geometry:`` mapping (the config section); any other key is an error.
GEOMETRY_KEYS = ("variant", "name", "h", "u", "d", "s", "theta_deg", "joints")
#: Two joints closer than this (mm) coincide; joints within it of one line are collinear.
JOINT_TOLERANCE_MM = 1e-6

# Unit directions of the six joints about the z axis, as used by the Sec. 2.2 formulas:
# (x, y) multipliers of the radial distance (-90, -30, 30, 90, 150, 210 degrees).
_R3_2 = math.sqrt(3.0) / 2.0
_DIRS = np.array([[0.0, -1.0], [_R3_2, -0.5], [_R3_2, 0.5], [0.0, 1.0], [-_R3_2, 0.5], [-_R3_2, -0.5]])


def _dirs_exact() -> tuple[tuple[Any, Any], ...]:
    """:data:`_DIRS` in exact sympy form (``sqrt(3)/2``, ``1/2``); sympy is imported on first use."""
    import sympy as sp

    r3, half = sp.sqrt(3) / 2, sp.Rational(1, 2)
    zero, one = sp.Integer(0), sp.Integer(1)
    return ((zero, -one), (r3, -half), (r3, half), (zero, one), (-r3, half), (-r3, -half))


def check_joint_layout(a: ArrayLike, b: ArrayLike, allow_coincident: bool = False) -> None:
    """Reject a degenerate joint layout before any computation.

    Parameters
    ----------
    a, b : array_like, shape (n, 3)
        Platform and base joints, mm (finite).
    allow_coincident : bool
        Accept pairs of coincident joints (3-6, 6-3 and 3-3 layouts, as members of
        :func:`layout_family` with a pair half-angle of 0 or 60 degrees); a set collapsed to a line or
        a point is rejected regardless.

    Raises
    ------
    ValueError
        Not an ``(n, 3)`` array of finite numbers, or one line naming the joints:
        ``geometry.joints.a: platform joints a1 and a4 coincide ...``,
        ``... joints b1-b6 lie in one point`` or ``... joints a1-a6 lie on one line``. Tolerance
        :data:`JOINT_TOLERANCE_MM`.
    """
    for label, side, value in (("a", "platform", a), ("b", "base", b)):
        arr = check_array(value, f"geometry.joints.{label}", (None, 3), unit="mm")
        n = arr.shape[0]
        centred = arr - arr.mean(axis=0)
        sv = np.linalg.svd(centred, compute_uv=False)
        if sv[0] < JOINT_TOLERANCE_MM:
            raise ValueError(f"geometry.joints.{label}: the {side} joints {label}1-{label}{n} lie in one point")
        if not allow_coincident:
            dist = np.linalg.norm(arr[:, None, :] - arr[None, :, :], axis=-1)
            close = np.argwhere(np.triu(dist < JOINT_TOLERANCE_MM, k=1))
            if close.size:
                i, j = (int(v) for v in close[0])
                raise ValueError(
                    f"geometry.joints.{label}: {side} joints {label}{i + 1} and {label}{j + 1} coincide "
                    f"({dist[i, j]:.3g} mm apart; tolerance {JOINT_TOLERANCE_MM:g} mm)"
                )
        if sv[1] < JOINT_TOLERANCE_MM:
            raise ValueError(f"geometry.joints.{label}: the {side} joints {label}1-{label}{n} lie on one line")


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
    meta : dict
        Free-form provenance (e.g. the :func:`layout_family` parameters); not compared.
    allow_coincident : bool
        Accept coincident joint pairs (see :func:`check_joint_layout`); set by :func:`layout_family`.

    Raises
    ------
    ValueError
        Joints not 6 x 3 or not finite, a degenerate layout (:func:`check_joint_layout`), or an invalid
        dimension; one line naming it.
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
    allow_coincident: bool = field(default=False, compare=False, repr=False)

    def __post_init__(self) -> None:
        for label in ("a", "b"):
            arr = np.array(getattr(self, label), dtype=float)
            if arr.shape != (6, 3):
                raise ValueError(f"geometry joints '{label}' must have shape (6, 3); got {arr.shape}")
            if not np.all(np.isfinite(arr)):
                raise ValueError(f"geometry joints '{label}' contain NaN or inf")
            arr.setflags(write=False)
            object.__setattr__(self, label, arr)
        check_joint_layout(self.a, self.b, allow_coincident=bool(self.allow_coincident))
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
    import sympy as sp

    del h
    if theta is None:
        theta = sp.Rational(34) * sp.pi / 180
    u, d, s = (sp.nsimplify(v) for v in (u, d, s))
    ra = u + s * sp.cos(theta)
    rb = d - s * sp.cos(theta)
    dirs = _dirs_exact()
    a = sp.Matrix([[ra * cx, ra * cy, -s * sp.sin(theta)] for cx, cy in dirs])
    b = sp.Matrix([[rb * cx, rb * cy, s * sp.sin(theta)] for cx, cy in dirs])
    return a, b


def paper_table_joints_exact() -> tuple[sp.Matrix, sp.Matrix]:
    """The Sec. 4.1 joint table as exact Rationals (the printed decimals, mm)."""
    import sympy as sp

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


def load_geometry(spec: Geometry | str | os.PathLike[str] | Mapping[str, Any] = "paper_table") -> Geometry:
    """Build a :class:`Geometry`: the one parser of every geometry input of the API, CLI and stages.

    Parameters
    ----------
    spec : Geometry, str, path or mapping
        * a :class:`Geometry` (returned as is);
        * a variant name, ``"paper_table"`` or ``"paper_formula"`` (a ``str`` that is one of
          :data:`VARIANTS` is always a variant, never a file);
        * a ``geometry:`` mapping: keys :data:`GEOMETRY_KEYS` only: ``variant`` (default
          ``paper_table``), ``name``, dimensions ``h, u, d, s, theta_deg`` (default the paper's), and
          for ``custom`` ``joints: {a: 6x3, b: 6x3}`` (mm);
        * a config overlay ``{geometry: {...}, <other config sections>}`` such as
          ``results/design/recommended.yaml``: validated with :func:`isolator.config.validate_config`
          and ITS ``geometry:`` loaded;
        * a path (``str`` that is not a variant, or ``os.PathLike``) to a YAML file holding an overlay
          or a bare ``geometry:`` mapping (read with :func:`isolator.config.read_yaml`, validated).

    Returns
    -------
    Geometry

    Raises
    ------
    ValueError
        One line: an unknown key (named), an unknown variant, a mapping of other config sections
        without ``geometry:``, a missing file, missing or malformed joints, invalid dimensions, or a
        degenerate layout (:func:`check_joint_layout`). Config errors are
        :class:`isolator.config.ConfigError`, a ``ValueError``.
    """
    if isinstance(spec, Geometry):
        return spec
    if isinstance(spec, str) and spec in VARIANTS:
        return _from_mapping({"variant": spec})
    if isinstance(spec, (str, os.PathLike)):
        return _from_file(spec)
    if isinstance(spec, Mapping):
        if "geometry" in spec:
            return _from_overlay(spec, "geometry overlay")
        unknown = [k for k in spec if k not in GEOMETRY_KEYS]
        if unknown and len(unknown) == len(spec) and set(unknown) <= set(_config_sections()):
            raise ValueError(
                f"geometry: a config overlay must hold a geometry: section; got only {', '.join(map(repr, unknown))}"
            )
        return _from_mapping(spec)
    raise ValueError(
        "geometry must be a Geometry, a variant name, a geometry mapping, a config overlay or a YAML path; "
        f"got {type(spec).__name__}"
    )


@lru_cache(maxsize=1)
def _config_sections() -> tuple[str, ...]:
    """Top-level sections of the configuration (the schema's properties)."""
    from .config import load_schema

    return tuple(load_schema()["properties"])


def _from_overlay(data: Mapping[str, Any], where: str) -> Geometry:
    """The geometry of a config overlay (or a whole config), validated as a config."""
    from .config import ConfigError, validate_config

    check_keys(data, _config_sections(), where)
    if not isinstance(data["geometry"], Mapping):
        raise ConfigError(f"{where}: geometry: must be a mapping; got {type(data['geometry']).__name__}")
    cfg = copy.deepcopy(dict(data))
    validate_config(cfg)
    return _from_mapping(cfg["geometry"])


def _from_file(path: str | os.PathLike[str]) -> Geometry:
    """A YAML file holding a config overlay or a bare ``geometry:`` mapping."""
    from .config import ConfigError, read_yaml

    if not Path(path).is_file():
        raise ConfigError(
            f"geometry {str(path)!r}: not a variant ({', '.join(v for v in VARIANTS if v != 'custom')}) "
            "and cannot read it as a YAML file (no such file)"
        )
    data = read_yaml(path)
    if not isinstance(data, Mapping):
        raise ConfigError(f"{path}: a geometry file must hold a mapping; got {type(data).__name__}")
    overlay = data if "geometry" in data else {"geometry": data}
    try:
        return _from_overlay(overlay, str(path))
    except ValueError as exc:
        raise ConfigError(f"{path}: {exc}") from None


def _from_mapping(spec: Mapping[str, Any]) -> Geometry:
    """A ``geometry:`` mapping (keys :data:`GEOMETRY_KEYS`)."""
    cfg = dict(check_keys(spec, GEOMETRY_KEYS, "geometry"))
    variant = cfg.get("variant", "paper_table")
    if variant not in VARIANTS:
        raise ValueError(f"geometry variant must be one of {', '.join(VARIANTS)}; got {variant!r}")
    dims: dict[str, float] = {}
    for k, v in PAPER_DIMENSIONS.items():
        try:
            dims[k] = float(cfg.get(k, v))
        except (TypeError, ValueError):
            raise ValueError(f"geometry '{k}' must be a number; got {cfg[k]!r}") from None
        if not math.isfinite(dims[k]):
            raise ValueError(f"geometry '{k}' must be finite; got {dims[k]}")
    if dims["u"] >= dims["d"]:
        raise ValueError(f"geometry 'u' ({dims['u']}) must be smaller than 'd' ({dims['d']})")
    label = str(cfg.get("name", variant))
    if variant != "custom" and "joints" in cfg:
        raise ValueError(f"geometry.joints: only used with variant 'custom' (variant is {variant!r})")
    if variant == "paper_table":
        return Geometry(label, np.array(PAPER_TABLE_A), np.array(PAPER_TABLE_B), **dims)
    if variant == "paper_formula":
        a, b = joints_from_formula(**dims)
        return Geometry(label, a, b, **dims)
    joints = cfg.get("joints")
    if not isinstance(joints, Mapping) or "a" not in joints or "b" not in joints:
        raise ValueError("geometry variant 'custom' needs joints: {a: 6x3, b: 6x3} in mm")
    check_keys(joints, ("a", "b"), "geometry.joints")
    try:
        a = np.array(joints["a"], dtype=float)
        b = np.array(joints["b"], dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"geometry joints must be numeric 6x3 arrays: {exc}") from None
    return Geometry(label, a, b, **dims)


# parameterised joint layouts (issue 9)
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
      ``beta = 0`` likewise on the base. Such members are built (``allow_coincident``: shared
      joints are a real design, the sweep scores them), while a ``custom`` geometry given as input
      with two coincident joints is rejected as a typing error.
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
        allow_coincident=True,
        **dims,
    )


def paper_family_parameters() -> tuple[float, float]:
    """``(alpha_deg, beta_deg)`` of :func:`layout_family` that reproduce the Sec. 2.2 layout: ``(30, 30)``.

    References
    ----------
    Zheng et al. (2023), Sec. 2.2.
    """
    return 30.0, 30.0


def check_geometry(geometry: Any) -> Geometry:
    """``geometry`` if it is a parsed :class:`Geometry` (never a name or mapping), else a one-line TypeError."""
    if not isinstance(geometry, Geometry):
        raise TypeError(
            f"geometry must be a Geometry (use isolator.load_geometry first); got {type(geometry).__name__}"
        )
    return geometry
