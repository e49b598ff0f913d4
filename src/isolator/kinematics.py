r"""Inverse kinematics (Eq. 46), THE line Jacobian of the legs, its conditioning and THE singular threshold.

Poses are ``(P, R)``: platform origin ``P`` in the base frame (mm, ``(..., 3)``) and rotation ``R``
(platform to base, ``(..., 3, 3)``); conventions (order of ``x``, sign of ``q_d``, Euler angles,
units) are in ``docs/equations.md``.

The line Jacobian
-----------------
Differentiating Eq. 46, ``l_i e_i = P + R a_i - b_i``, along a platform twist ``(v, omega)`` (velocity
of the platform origin and angular velocity, base frame) gives ``ldot_i = e_i . v + ((R a_i) x e_i) .
omega``: row ``i`` of the 6 x 6 line Jacobian is ``(e_i, (R a_i) x e_i)``. :func:`line_jacobian` builds
it in three row forms (``rows``), the one place the library does:

``"unit"``
    ``(e_i, (R a_i) x e_i)`` with the unit leg direction ``e_i``: the twist-to-leg-rate map (mm/s and
    rad/s to mm/s), used for the stiffness ``K = J^T diag(k_d) J`` and the condition numbers of the
    singularity stage.
``"leg"``
    ``(w_i, (R a_i) x w_i)`` with the leg vector ``w_i = l_i e_i`` (not normalised): its determinant
    is polynomial in the pose, ``det = (prod_i l_i) det J_unit``, and ``det J_x^q = 2^13 det J_leg``
    (Eq. 47; :mod:`isolator.singular`).
``"scaled"``
    ``(e_i, ((R a_i) x e_i) / r)`` with the platform radius ``r = max_i |a_i|``: both column blocks are
    dimensionless and of order one, so its inverse condition number is a distance to singularity that
    does not depend on the unit of length. THE singularity test (:func:`is_singular`) uses it.

(Before issue 13 both "unit" and "scaled" were called "normalised" in different modules.)

One threshold
-------------
A pose is singular when the inverse condition number of the scaled line Jacobian is below
:data:`SINGULAR_INVERSE_CONDITION` (``1e-9``): the design study's nominal-pose flag, ``isolator check``
and the margins to the singular set (:mod:`isolator.singular.margins`) all use :func:`is_singular`.
On the configured geometries singular poses have inverse conditions of ``1e-16`` or less (exact zeros
to rounding) and regular ones ``1e-5`` or more, so any threshold between decides the same.

References
----------
Zheng et al. (2023), Eqs. 22, 46, 47.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .checks import check_choice
from .geometry import Geometry, check_geometry, load_geometry
from .quaternion import pose_from_dual_quaternion

FloatArray = NDArray[np.float64]

__all__ = [
    "LINE_JACOBIAN_ROWS",
    "SINGULAR_INVERSE_CONDITION",
    "check_pose",
    "leg_vectors",
    "leg_lengths",
    "leg_lengths_from_dual_quaternion",
    "platform_radius",
    "line_jacobian",
    "singular_values",
    "condition_number",
    "inverse_condition",
    "is_singular",
    "conditioning",
]

#: Row forms of :func:`line_jacobian` (module docstring).
LINE_JACOBIAN_ROWS = ("unit", "leg", "scaled")

#: Below this inverse condition number of the scaled line Jacobian a pose is singular (the one threshold).
SINGULAR_INVERSE_CONDITION = 1e-9


def check_pose(P: ArrayLike, R: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Validate a pose and return it as float arrays.

    Parameters
    ----------
    P : array_like, shape (..., 3)
        Position, mm.
    R : array_like, shape (..., 3, 3)
        Rotation matrix (platform to base); must be orthonormal with det +1 to 1e-6.

    Returns
    -------
    P, R : ndarray

    Raises
    ------
    ValueError
        Wrong shape, NaN/inf, or ``R`` not a rotation; the message names the argument.
    """
    P = np.asarray(P, dtype=float)
    R = np.asarray(R, dtype=float)
    if P.shape[-1:] != (3,):
        raise ValueError(f"P must have shape (..., 3) in mm; got {P.shape}")
    if R.shape[-2:] != (3, 3):
        raise ValueError(f"R must have shape (..., 3, 3); got {R.shape}")
    if not np.all(np.isfinite(P)):
        raise ValueError("P contains NaN or inf")
    if not np.all(np.isfinite(R)):
        raise ValueError("R contains NaN or inf")
    err = np.abs(np.einsum("...ji,...jk->...ik", R, R) - np.eye(3)).max(initial=0.0)
    if err > 1e-6 or np.any(np.linalg.det(R) < 0):
        raise ValueError(f"R must be a rotation matrix (orthonormal, det +1); |R^T R - I| = {err:.2e}")
    return P, R


def leg_vectors(geometry: Geometry | str, P: ArrayLike, R: ArrayLike) -> NDArray[np.float64]:
    r"""Outrigger vectors ``P + R a_i - b_i`` in the base frame (Eqs. 22, 46).

    Parameters
    ----------
    geometry : Geometry or str
        Joint geometry (or a variant name for :func:`isolator.geometry.load_geometry`).
    P : array_like, shape (..., 3)
        Platform position, mm.
    R : array_like, shape (..., 3, 3)
        Platform rotation (Eq. 17 or Eq. 20).

    Returns
    -------
    ndarray, shape (..., 6, 3)
        Vector from base joint ``b_i`` to platform joint ``P + R a_i``, mm.

    Notes
    -----
    .. math:: l_i e_i = P + R a_i - b_i

    References
    ----------
    Zheng et al. (2023), Eqs. 22 and 46.
    """
    g = load_geometry(geometry)
    P, R = check_pose(P, R)
    Ra = np.einsum("...jk,ik->...ij", R, g.a)
    return P[..., None, :] + Ra - g.b


def leg_lengths(geometry: Geometry | str, P: ArrayLike, R: ArrayLike) -> NDArray[np.float64]:
    r"""Outrigger lengths at a pose (Eq. 46).

    Parameters
    ----------
    geometry : Geometry or str
        Joint geometry.
    P : array_like, shape (..., 3)
        Platform position, mm.
    R : array_like, shape (..., 3, 3)
        Platform rotation.

    Returns
    -------
    ndarray, shape (..., 6)
        Lengths, mm.

    Notes
    -----
    .. math:: \|l_i\|^2 = (P + R a_i - b_i)\cdot(P + R a_i - b_i)

    References
    ----------
    Zheng et al. (2023), Eq. 46.
    """
    return np.linalg.norm(leg_vectors(geometry, P, R), axis=-1)


def leg_lengths_from_dual_quaternion(geometry: Geometry | str, x: ArrayLike) -> NDArray[np.float64]:
    """Outrigger lengths of the pose encoded by ``x = (q_r, q_d)`` (vector parts first), mm.

    References
    ----------
    Zheng et al. (2023), Eqs. 21 and 46.
    """
    P, R = pose_from_dual_quaternion(x)
    return leg_lengths(geometry, P, R)



def platform_radius(geometry: Geometry) -> float:
    """``r = max_i |a_i|``, mm: the length that scales the moment columns of the ``"scaled"`` line Jacobian."""
    return float(np.max(np.linalg.norm(check_geometry(geometry).a, axis=1)))


def line_jacobian(geometry: Geometry, P: ArrayLike, R: ArrayLike, rows: str = "unit") -> FloatArray:
    r"""The 6 x 6 line Jacobian of the legs, batched over poses (derivative of Eq. 46).

    Parameters
    ----------
    geometry : Geometry
    P : array_like, shape (..., 3)
        Platform positions, mm.
    R : array_like, shape (..., 3, 3)
        Rotations, platform to base (batch shape broadcast with ``P``'s).
    rows : {"unit", "leg", "scaled"}
        Row form (module docstring): unit leg directions, leg vectors, or unit directions with the
        moment columns divided by the platform radius.

    Returns
    -------
    ndarray, shape (..., 6, 6)
        Columns (velocity x, y, z, angular velocity x, y, z).

    Raises
    ------
    ValueError
        Not a Geometry, an unknown ``rows``, or a malformed pose (:func:`check_pose`).

    Notes
    -----
    .. math:: \dot l_i = e_i^T v + ((R a_i) \times e_i)^T \omega, \qquad
              l_i e_i = P + R a_i - b_i \quad (\text{Eq. 46})

    References
    ----------
    Zheng et al. (2023), Eqs. 46, 47.
    """
    check_geometry(geometry)
    check_choice(rows, "rows", LINE_JACOBIAN_ROWS)
    P, R = check_pose(P, R)
    Ra = np.einsum("...jk,ik->...ij", R, geometry.a)
    w = P[..., None, :] + Ra - geometry.b
    if rows != "leg":
        w = w / np.linalg.norm(w, axis=-1, keepdims=True)
    J = np.concatenate([w, np.cross(Ra, w)], axis=-1)
    if rows == "scaled":
        J[..., 3:] /= platform_radius(geometry)
    return J


def singular_values(geometry: Geometry, P: ArrayLike, R: ArrayLike, rows: str = "unit") -> FloatArray:
    """Singular values of :func:`line_jacobian`, descending along the last axis, shape ``(..., 6)``.

    References
    ----------
    Zheng et al. (2023), Eq. 46 (the Jacobian of its leg lengths).
    """
    return np.linalg.svd(line_jacobian(geometry, P, R, rows), compute_uv=False)


def condition_number(
    geometry: Geometry, P: ArrayLike, R: ArrayLike, rows: str = "unit"
) -> tuple[FloatArray, FloatArray]:
    r"""2-norm condition number and smallest singular value of the line Jacobian, batched.

    Returns
    -------
    cond, sigma_min : ndarray, shape of the pose batch
        :math:`\kappa_2 = \sigma_{max}/\sigma_{min}` (``inf`` where ``sigma_min == 0``).

    References
    ----------
    Zheng et al. (2023), Eq. 46 (the Jacobian of its leg lengths).
    """
    s = singular_values(geometry, P, R, rows)
    with np.errstate(divide="ignore"):
        cond = np.where(s[..., -1] > 0, s[..., 0] / np.where(s[..., -1] > 0, s[..., -1], 1.0), np.inf)
    return cond, s[..., -1]


def inverse_condition(
    geometry: Geometry, P: ArrayLike, R: ArrayLike, rows: str = "scaled"
) -> tuple[FloatArray, FloatArray]:
    r"""Inverse condition number and smallest singular value of the line Jacobian, batched.

    The default row form is ``"scaled"``, the one :func:`is_singular` and the design study use.

    Returns
    -------
    inv, sigma_min : ndarray, shape of the pose batch
        :math:`\kappa^{-1} = \sigma_{min}/\sigma_{max}` (0 at a singularity, 1 at best).

    References
    ----------
    Zheng et al. (2023), Eq. 46 (the Jacobian of its leg lengths).
    """
    s = singular_values(geometry, P, R, rows)
    return s[..., -1] / s[..., 0], s[..., -1]


def is_singular(geometry: Geometry, P: ArrayLike, R: ArrayLike) -> NDArray[np.bool_]:
    """``inverse_condition(rows="scaled") < SINGULAR_INVERSE_CONDITION``: THE singularity test, batched.

    References
    ----------
    Zheng et al. (2023), Eq. 47 (forward singularity: ``det J_x^q = 2^13 det J_leg = 0``).
    """
    return inverse_condition(geometry, P, R, "scaled")[0] < SINGULAR_INVERSE_CONDITION


def conditioning(geometry: Geometry, P: ArrayLike, R: ArrayLike) -> dict[str, float]:
    r"""Distance-to-singularity measures of the scaled line Jacobian at one pose.

    Parameters
    ----------
    geometry : Geometry
    P : array_like, shape (3,)
        Platform position, mm.
    R : array_like, shape (3, 3)
        Rotation, platform to base.

    Returns
    -------
    dict
        ``inverse_condition_number`` (0 at a singularity, 1 at best) and ``smallest_singular_value``.

    Notes
    -----
    .. math:: J_n = [\, e_i^T,\; ((R a_i)\times e_i)^T / r \,], \qquad
              \kappa^{-1} = \sigma_{\min}(J_n) / \sigma_{\max}(J_n)

    References
    ----------
    Zheng et al. (2023), Eq. 46 (the Jacobian of its leg lengths).
    """
    inv, smin = inverse_condition(geometry, P, R, "scaled")
    return {"inverse_condition_number": float(inv), "smallest_singular_value": float(smin)}
