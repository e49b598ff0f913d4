"""Inverse kinematics of the isolator (Eq. 46).

Poses are ``(P, R)``: platform origin ``P`` in the base frame (mm, ``(..., 3)``) and rotation
``R`` (platform to base, ``(..., 3, 3)``). Dual-quaternion poses use
``x = (q_r1, q_r2, q_r3, q_r0, q_d1, q_d2, q_d3, q_d0)``, vector parts first, scalar last.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .geometry import Geometry, load_geometry
from .quaternion import pose_from_dual_quaternion

__all__ = ["leg_vectors", "leg_lengths", "leg_lengths_from_dual_quaternion", "check_pose"]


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
