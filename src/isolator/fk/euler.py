r"""The traditional rotation-matrix model of Sec. 4.4 (Fig. 10): residuals and analytic Jacobian, NumPy.

Unknowns ``y = (P_x, P_y, P_z, alpha, beta, gamma)`` (mm, radians), ``R`` by Eq. 17, residuals
``f_i(y) = |P + R a_i - b_i|^2 - l_i^2`` (Eq. 46). The reference update rule
:class:`isolator.fk.reference.NewtonEuler` uses these; the compiled driver computes the same rows
through the angular velocity (``J = [2 v_i | 2 (R a_i x v_i)^T T]``,
:func:`isolator.fk.kernels.euler_residual_jacobian`), checked against them and iterate by iterate.
Conventions are in ``docs/equations.md``.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..geometry import Geometry

FloatArray = NDArray[np.float64]

__all__ = ["GIMBAL_LOCK_COS", "euler_rotation_derivatives", "euler_leg_residual", "euler_leg_jacobian"]

#: Gimbal lock of Eq. 17's angles: at ``|cos(beta)| <= GIMBAL_LOCK_COS`` the Euler rates of a rotation are
#: undefined (the map ``T`` from rates to angular velocity has condition number ~1 / |cos(beta)|, 1e8
#: here), so Newton on the rotation-matrix model stops there with status ``singular`` in both backends
#: (:class:`isolator.fk.reference.NewtonEuler`, :func:`isolator.fk.kernels._euler_newton_step`) instead of
#: taking a step of ~1e8 rad.
GIMBAL_LOCK_COS = 1e-8


def euler_rotation_derivatives(angles: ArrayLike) -> tuple[FloatArray, FloatArray]:
    r"""``R`` of Eq. 17 and its partial derivatives with respect to ``(alpha, beta, gamma)``.

    Parameters
    ----------
    angles : array_like, shape (3,)
        ``(alpha, beta, gamma)`` in radians.

    Returns
    -------
    R : ndarray, shape (3, 3)
    dR : ndarray, shape (3, 3, 3)
        ``dR[j] = dR / d angle_j``.

    Notes
    -----
    .. math:: R = R_z(\gamma) R_y(\beta) R_x(\alpha), \quad
        \partial_\alpha R = R_z R_y R_x', \; \partial_\beta R = R_z R_y' R_x, \; \partial_\gamma R = R_z' R_y R_x

    References
    ----------
    Zheng et al. (2023), Eq. 17.
    """
    a, b, g = (float(v) for v in np.asarray(angles, dtype=float))
    sa, ca, sb, cb, sg, cg = math.sin(a), math.cos(a), math.sin(b), math.cos(b), math.sin(g), math.cos(g)
    R = np.array(
        [
            [cb * cg, sa * sb * cg - ca * sg, ca * sb * cg + sa * sg],
            [cb * sg, ca * cg + sa * sb * sg, -sa * cg + ca * sb * sg],
            [-sb, sa * cb, ca * cb],
        ]
    )
    d_alpha = [
        [0.0, ca * sb * cg + sa * sg, -sa * sb * cg + ca * sg],
        [0.0, -sa * cg + ca * sb * sg, -ca * cg - sa * sb * sg],
        [0.0, ca * cb, -sa * cb],
    ]
    d_beta = [
        [-sb * cg, sa * cb * cg, ca * cb * cg],
        [-sb * sg, sa * cb * sg, ca * cb * sg],
        [-cb, -sa * sb, -ca * sb],
    ]
    d_gamma = [
        [-cb * sg, -sa * sb * sg - ca * cg, -ca * sb * sg + sa * cg],
        [cb * cg, -ca * sg + sa * sb * cg, sa * sg + ca * sb * cg],
        [0.0, 0.0, 0.0],
    ]
    return R, np.array([d_alpha, d_beta, d_gamma])


def _times_rows(M: FloatArray, a: FloatArray) -> FloatArray:
    """Rows ``M a_i`` for joints ``a`` (6, 3), summed left to right as the kernel does."""
    return M[None, :, 0] * a[:, 0:1] + M[None, :, 1] * a[:, 1:2] + M[None, :, 2] * a[:, 2:3]


def euler_leg_residual(geometry: Geometry, lengths: ArrayLike, y: ArrayLike) -> FloatArray:
    r"""Residuals of the rotation-matrix model, ``f_i(y) = |P + R a_i - b_i|^2 - l_i^2`` (Eq. 46).

    Parameters
    ----------
    geometry : Geometry
        Joints ``a_i``, ``b_i``, mm.
    lengths : array_like, shape (6,)
        Leg lengths, mm.
    y : array_like, shape (6,)
        ``(P_x, P_y, P_z, alpha, beta, gamma)``: mm and radians (Eq. 17).

    Returns
    -------
    ndarray, shape (6,), mm^2

    References
    ----------
    Zheng et al. (2023), Eqs. 17, 46; Sec. 4.4.
    """
    g = geometry
    y = np.asarray(y, dtype=float)
    R, _ = euler_rotation_derivatives(y[3:])
    v = y[:3] + _times_rows(R, g.a) - g.b
    lengths = np.asarray(lengths, dtype=float)
    return (v[:, 0] * v[:, 0] + v[:, 1] * v[:, 1] + v[:, 2] * v[:, 2]) - lengths * lengths


def euler_leg_jacobian(geometry: Geometry, y: ArrayLike) -> FloatArray:
    r"""Analytic Jacobian of :func:`euler_leg_residual` with respect to ``y = (P, alpha, beta, gamma)``.

    Returns
    -------
    ndarray, shape (6, 6)

    Notes
    -----
    With :math:`v_i = P + R a_i - b_i`:

    .. math:: \frac{\partial f_i}{\partial P} = 2 v_i^T, \qquad
        \frac{\partial f_i}{\partial \phi_j} = 2 v_i^T \frac{\partial R}{\partial \phi_j} a_i

    References
    ----------
    Zheng et al. (2023), Eqs. 17, 46.
    """
    g = geometry
    y = np.asarray(y, dtype=float)
    R, dR = euler_rotation_derivatives(y[3:])
    v = y[:3] + _times_rows(R, g.a) - g.b
    J = np.empty((6, 6))
    J[:, :3] = 2.0 * v
    for j in range(3):
        w = _times_rows(dR[j], g.a)
        J[:, 3 + j] = 2.0 * (v[:, 0] * w[:, 0] + v[:, 1] * w[:, 1] + v[:, 2] * w[:, 2])
    return J
