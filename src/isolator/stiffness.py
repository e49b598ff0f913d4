"""Stiffness sizing of the isolator (Sec. 4.1, Eqs. 41-45) and the linearised stiffness matrix.

Units: N/mm for stiffness, N for loads, mm for lengths; angles in degrees unless a name ends in
``_rad``. The outrigger angle ``theta`` is measured from the horizontal plane.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import sympy as sp
from numpy.typing import ArrayLike, NDArray

from .geometry import Geometry, initial_leg_length_printed
from .kinematics import leg_lengths, line_jacobian

__all__ = [
    "outrigger_stiffness",
    "vertical_stiffness",
    "lateral_stiffness",
    "stiffness_ratios",
    "balanced_angle_deg",
    "balanced_angle_exact",
    "static_deformation",
    "leg_range_geometric",
    "leg_range_printed_reading",
    "cartesian_stiffness",
    "StiffnessSizing",
    "size_isolator",
]


def outrigger_stiffness(k_s: float, k_m: float) -> float:
    r"""Outrigger stiffness from the spring and the two metal-rubber rings in series (Eq. 45).

    Parameters
    ----------
    k_s : float
        Oblique-spring stiffness, N/mm.
    k_m : float
        Annular metal-rubber stiffness, N/mm.

    Returns
    -------
    float
        :math:`k_d`, N/mm.

    Notes
    -----
    .. math:: \frac{1}{k_d} = \frac{1}{k_s} + \frac{2}{k_m}

    References
    ----------
    Zheng et al. (2023), Eq. 45.
    """
    if k_s <= 0 or k_m <= 0:
        raise ValueError(f"k_s and k_m must be positive; got k_s={k_s}, k_m={k_m}")
    return 1.0 / (1.0 / k_s + 2.0 / k_m)


def vertical_stiffness(k_n: float | ArrayLike, theta_deg: float | ArrayLike) -> NDArray[np.float64]:
    r"""Approximate vertical stiffness (Eq. 41).

    Notes
    -----
    .. math:: k_z = 6 k_n \sin\theta

    References
    ----------
    Zheng et al. (2023), Eq. 41.
    """
    return 6.0 * np.asarray(k_n) * np.sin(np.radians(theta_deg))


def lateral_stiffness(
    k_n: float | ArrayLike, theta_deg: float | ArrayLike
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    r"""Approximate horizontal stiffnesses ``(k_x, k_y)`` (Eq. 42).

    Notes
    -----
    .. math::
        k_x = 4 k_n \cos\theta \sin 60^\circ = 2\sqrt3\, k_n\cos\theta, \qquad
        k_y = 2 k_n\cos\theta + 4 k_n \cos\theta\cos 60^\circ = 4 k_n \cos\theta

    References
    ----------
    Zheng et al. (2023), Eq. 42.
    """
    c = np.cos(np.radians(theta_deg))
    k = np.asarray(k_n)
    return 2.0 * math.sqrt(3.0) * k * c, 4.0 * k * c


def stiffness_ratios(theta_deg: float | ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    r"""Stiffness ratios ``r_k1 = k_x/k_z`` and ``r_k2 = k_y/k_z`` (Eq. 43).

    Notes
    -----
    .. math:: r_{k1} = \frac{\sqrt3}{3}\cot\theta, \qquad r_{k2} = \frac23 \cot\theta

    References
    ----------
    Zheng et al. (2023), Eq. 43, Fig. 6.
    """
    cot = 1.0 / np.tan(np.radians(theta_deg))
    return math.sqrt(3.0) / 3.0 * cot, 2.0 / 3.0 * cot


def balanced_angle_exact() -> sp.Expr:
    r"""Exact angle (radians) where :math:`k_z = \max(k_x, k_y)`, i.e. :math:`r_{k2} = 1` (Eq. 44).

    Since :math:`r_{k2} \ge r_{k1}` for all :math:`\theta`, :math:`\max(k_x, k_y) = k_y` and
    Eq. 44 reduces to :math:`\tfrac23\cot\theta = 1`, so :math:`\theta^* = \arctan(2/3)`.

    References
    ----------
    Zheng et al. (2023), Eqs. 43-44.
    """
    th = sp.symbols("theta", positive=True)
    sol = sp.solve(sp.Eq(sp.Rational(2, 3) * sp.cot(th), 1), th)
    sol = [s for s in sol if s.is_real and 0 < s < sp.pi / 2]
    if len(sol) != 1:
        raise RuntimeError(f"expected one balanced angle in (0, pi/2); got {sol}")
    return sp.simplify(sol[0])


def balanced_angle_deg() -> float:
    """:func:`balanced_angle_exact` in degrees, as a float."""
    return float(sp.deg(balanced_angle_exact()).evalf(30))


def static_deformation(load: float, stiffness: float) -> float:
    """Static deflection ``load / stiffness`` (mm) under a load in N and a stiffness in N/mm (Sec. 4.1)."""
    if stiffness <= 0:
        raise ValueError(f"stiffness must be positive; got {stiffness}")
    return load / stiffness


def leg_range_geometric(geometry: Geometry, deformation: float) -> tuple[float, float]:
    """Leg-length range when the platform moves vertically by ``+-deformation`` from nominal (Eq. 46).

    Returns the minimum and maximum over the six legs of the lengths at
    ``P = (0, 0, h -+ deformation)``, ``R = I``, in mm.
    """
    R = np.eye(3)
    lo = leg_lengths(geometry, [0.0, 0.0, geometry.h - deformation], R)
    hi = leg_lengths(geometry, [0.0, 0.0, geometry.h + deformation], R)
    both = np.concatenate([lo, hi])
    return float(both.min()), float(both.max())


def leg_range_printed_reading(l0: float, deformation: float, theta_deg: float) -> tuple[float, float]:
    r"""The reading that reproduces the paper's printed range: :math:`l_0 \pm \delta/\sin\theta`.

    This is *not* the geometric relation (a vertical displacement :math:`\delta` changes a leg at
    angle :math:`\theta` by about :math:`\delta\sin\theta`); it is kept to explain the printed
    numbers of Sec. 4.1.
    """
    half = deformation / math.sin(math.radians(theta_deg))
    return l0 - half, l0 + half


def cartesian_stiffness(geometry: Geometry, k_d: float | ArrayLike, P: ArrayLike, R: ArrayLike) -> NDArray:
    r"""Linearised Cartesian stiffness :math:`K = J^T \mathrm{diag}(k_d) J` (no preload terms).

    Parameters
    ----------
    geometry : Geometry
    k_d : float or array_like, shape (6,)
        Axial stiffness of each outrigger, N/mm.
    P, R : pose

    Returns
    -------
    ndarray, shape (6, 6)
        In the order (x, y, z, rot_x, rot_y, rot_z): N/mm, N/rad and N mm/rad blocks.
    """
    J = line_jacobian(geometry, P, R, rows="unit")
    k = np.broadcast_to(np.asarray(k_d, dtype=float), (6,))
    return J.T @ (k[:, None] * J)


@dataclass(frozen=True)
class StiffnessSizing:
    """Every quantity of the Sec. 4.1 sizing, recomputed (N/mm, N, mm, degrees)."""

    theta_deg: float
    theta_balanced_deg: float
    k_s: float
    k_m: float
    k_d: float
    k_z: float
    k_x: float
    k_y: float
    r_k1: float
    r_k2: float
    isolator_stiffness: float
    rated_load: float
    deformation: float
    l0_printed_formula: float
    l0_joints: float
    l_min: float
    l_max: float
    l_min_printed_reading: float
    l_max_printed_reading: float
    K_diag: tuple[float, float, float, float, float, float]
    K_ratio_x_z: float


def size_isolator(geometry: Geometry, k_s: float, k_m: float, rated_load: float) -> StiffnessSizing:
    """Run the Sec. 4.1 sizing chain as printed, plus the independent stiffness matrix.

    The isolator stiffness is the vertical stiffness ``k_z`` of Eq. 41 with ``k_n = k_d`` of Eq. 45
    (the rated load acts vertically; at the balanced angle ``k_z = max(k_x, k_y)`` by Eq. 44).
    The static deformation is ``rated_load / k_z``. The leg range is computed geometrically
    (:func:`leg_range_geometric`); the printed-number reading is reported beside it.
    """
    th = float(geometry.theta_deg)
    k_d = outrigger_stiffness(k_s, k_m)
    k_z = float(vertical_stiffness(k_d, th))
    k_x, k_y = (float(v) for v in lateral_stiffness(k_d, th))
    r1, r2 = (float(v) for v in stiffness_ratios(th))
    delta = static_deformation(rated_load, k_z)
    l_nom = geometry.nominal_leg_lengths()
    l0 = float(np.mean(l_nom))
    lo, hi = leg_range_geometric(geometry, delta)
    plo, phi = leg_range_printed_reading(l0, delta, th)
    K = cartesian_stiffness(geometry, k_d, geometry.nominal_position, np.eye(3))
    diag = tuple(float(v) for v in np.diag(K))
    return StiffnessSizing(
        theta_deg=th,
        theta_balanced_deg=balanced_angle_deg(),
        k_s=k_s,
        k_m=k_m,
        k_d=k_d,
        k_z=k_z,
        k_x=k_x,
        k_y=k_y,
        r_k1=r1,
        r_k2=r2,
        isolator_stiffness=k_z,
        rated_load=rated_load,
        deformation=delta,
        l0_printed_formula=initial_leg_length_printed(geometry.h, geometry.s, th),
        l0_joints=l0,
        l_min=lo,
        l_max=hi,
        l_min_printed_reading=plo,
        l_max_printed_reading=phi,
        K_diag=diag,  # type: ignore[arg-type]
        K_ratio_x_z=diag[0] / diag[2],
    )
