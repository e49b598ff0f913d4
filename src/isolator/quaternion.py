"""Quaternion and dual-quaternion algebra in the paper's conventions.

Quaternions are ``(..., 4)`` arrays, vector part first and scalar last; dual quaternions ``(..., 8)``
arrays ``x = (q_r, q_d)``; Euler angles by Eq. 17 in radians unless a function says ``degrees``. These
conventions are stated once, in ``docs/equations.md``.

Sign convention of the dual part
--------------------------------
Expanding the point transformation of Eq. 21,
``[1, E] = u [1, a] conj*(u) = [1, q_r a q_r* + q_d q_r* - q_r q_d*]``, and the unit constraint of
Eq. 11/24 (``q_d q_r* + q_r q_d* = 0``) give ``P = 2 q_d q_r*``, hence ``q_d = P q_r / 2``
(Eq. 15: ``u_tq = [q, 0.5 t q]``). This module uses that convention throughout.
Eq. 48 as printed is the opposite sign, ``q_d = -P q_r / 2``; see
:func:`dual_part_eq48` for the printed formula, kept under its own name.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]

__all__ = [
    "quaternion_multiply",
    "quaternion_conjugate",
    "quaternion_norm",
    "quaternion_inverse",
    "rotate_vector",
    "rotation_from_quaternion",
    "quaternion_from_rotation",
    "rotation_from_euler",
    "euler_from_rotation",
    "dual_quaternion_multiply",
    "dual_quaternion_conjugate",
    "dual_quaternion_dual_conjugate",
    "dual_quaternion_compound_conjugate",
    "dual_quaternion_norm",
    "unit_dual_quaternion_residual",
    "dual_quaternion_from_pose",
    "pose_from_dual_quaternion",
    "dual_part_eq48",
    "transform_point",
]


def _as_quat(q: ArrayLike, name: str = "q") -> FloatArray:
    arr = np.asarray(q, dtype=float)
    if arr.shape[-1:] != (4,):
        raise ValueError(f"{name} must have shape (..., 4) ordered (q1, q2, q3, q0); got {arr.shape}")
    return arr


def _as_dq(u: ArrayLike, name: str = "x") -> FloatArray:
    arr = np.asarray(u, dtype=float)
    if arr.shape[-1:] != (8,):
        raise ValueError(
            f"{name} must have shape (..., 8) ordered (q_r1, q_r2, q_r3, q_r0, q_d1, q_d2, q_d3, q_d0); got {arr.shape}"
        )
    return arr


def quaternion_multiply(q: ArrayLike, p: ArrayLike) -> FloatArray:
    r"""Hamilton product ``q p`` of quaternions (Eq. 1).

    Parameters
    ----------
    q, p : array_like, shape (..., 4)
        Quaternions, vector part first, scalar last: ``(q1, q2, q3, q0)``. Broadcast together.

    Returns
    -------
    ndarray, shape (..., 4)
        The product, same ordering.

    Notes
    -----
    .. math:: q p = \{q_0 p + p_0 q + q \times p,\; q_0 p_0 - q \cdot p\}

    References
    ----------
    Zheng et al. (2023), Eq. 1.
    """
    q = _as_quat(q, "q")
    p = _as_quat(p, "p")
    qv, q0 = q[..., :3], q[..., 3:]
    pv, p0 = p[..., :3], p[..., 3:]
    vec = q0 * pv + p0 * qv + np.cross(qv, pv)
    sca = q0 * p0 - np.sum(qv * pv, axis=-1, keepdims=True)
    return np.concatenate([vec, sca], axis=-1)


def quaternion_conjugate(q: ArrayLike) -> FloatArray:
    r"""Conjugate ``q* = (-q, q0)`` (Eq. 3); quaternions ordered ``(q1, q2, q3, q0)``.

    Parameters
    ----------
    q : array_like, shape (..., 4)

    Returns
    -------
    ndarray, shape (..., 4)

    References
    ----------
    Zheng et al. (2023), Eq. 3.
    """
    q = _as_quat(q)
    out = q.copy()
    out[..., :3] *= -1.0
    return out


def quaternion_norm(q: ArrayLike) -> FloatArray:
    r"""Norm :math:`\|q\| = \sqrt{q_1^2+q_2^2+q_3^2+q_0^2}` (Eq. 3); order ``(q1, q2, q3, q0)``.

    Parameters
    ----------
    q : array_like, shape (..., 4)

    Returns
    -------
    ndarray, shape (...)

    References
    ----------
    Zheng et al. (2023), Eq. 3.
    """
    return np.linalg.norm(_as_quat(q), axis=-1)


def quaternion_inverse(q: ArrayLike) -> FloatArray:
    r"""Inverse :math:`q^{-1} = q^* / \|q\|^2` (Eq. 3); order ``(q1, q2, q3, q0)``.

    Raises
    ------
    ValueError
        If any quaternion has zero norm.

    References
    ----------
    Zheng et al. (2023), Eqs. 3-4.
    """
    q = _as_quat(q)
    n2 = np.sum(q * q, axis=-1, keepdims=True)
    if np.any(n2 == 0.0):
        raise ValueError("q has zero norm and no inverse")
    return quaternion_conjugate(q) / n2


def rotate_vector(q: ArrayLike, v: ArrayLike) -> FloatArray:
    r"""Rotate vectors by a unit quaternion: the vector part of ``q [v, 0] q*`` (Eq. 19).

    Parameters
    ----------
    q : array_like, shape (..., 4)
        Unit quaternion ``(q1, q2, q3, q0)``.
    v : array_like, shape (..., 3)

    Returns
    -------
    ndarray, shape (..., 3)

    References
    ----------
    Zheng et al. (2023), Eq. 19.
    """
    q = _as_quat(q)
    v = np.asarray(v, dtype=float)
    vq = np.concatenate([v, np.zeros(v.shape[:-1] + (1,))], axis=-1)
    return quaternion_multiply(quaternion_multiply(q, vq), quaternion_conjugate(q))[..., :3]


def rotation_from_quaternion(q: ArrayLike) -> FloatArray:
    r"""Rotation matrix of a unit quaternion (Eq. 20); quaternion ordered ``(q1, q2, q3, q0)``.

    Parameters
    ----------
    q : array_like, shape (..., 4)

    Returns
    -------
    ndarray, shape (..., 3, 3)

    Notes
    -----
    .. math::
        R = \begin{bmatrix}
        2q_0^2+2q_1^2-1 & 2q_1q_2-2q_0q_3 & 2q_1q_3+2q_0q_2\\
        2q_1q_2+2q_0q_3 & 2q_0^2+2q_2^2-1 & 2q_2q_3-2q_0q_1\\
        2q_1q_3-2q_0q_2 & 2q_2q_3+2q_0q_1 & 2q_0^2+2q_3^2-1\end{bmatrix}

    References
    ----------
    Zheng et al. (2023), Eq. 20.
    """
    q = _as_quat(q)
    q1, q2, q3, q0 = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    r = np.empty(q.shape[:-1] + (3, 3))
    r[..., 0, 0] = 2 * q0 * q0 + 2 * q1 * q1 - 1
    r[..., 0, 1] = 2 * q1 * q2 - 2 * q0 * q3
    r[..., 0, 2] = 2 * q1 * q3 + 2 * q0 * q2
    r[..., 1, 0] = 2 * q1 * q2 + 2 * q0 * q3
    r[..., 1, 1] = 2 * q0 * q0 + 2 * q2 * q2 - 1
    r[..., 1, 2] = 2 * q2 * q3 - 2 * q0 * q1
    r[..., 2, 0] = 2 * q1 * q3 - 2 * q0 * q2
    r[..., 2, 1] = 2 * q2 * q3 + 2 * q0 * q1
    r[..., 2, 2] = 2 * q0 * q0 + 2 * q3 * q3 - 1
    return r


def quaternion_from_rotation(R: ArrayLike) -> FloatArray:
    r"""Unit quaternion ``(q1, q2, q3, q0)`` of a rotation matrix, inverse of Eq. 20.

    Shepperd's method (largest-pivot branch, stable everywhere). The sign is fixed so that
    ``q0 >= 0`` (``q`` and ``-q`` give the same ``R``).

    Parameters
    ----------
    R : array_like, shape (..., 3, 3)
        Rotation matrices.

    Returns
    -------
    ndarray, shape (..., 4)

    References
    ----------
    Zheng et al. (2023), Eq. 20 (inverted).
    """
    R = np.asarray(R, dtype=float)
    if R.shape[-2:] != (3, 3):
        raise ValueError(f"R must have shape (..., 3, 3); got {R.shape}")
    m = R.reshape(-1, 3, 3)
    out = np.empty((m.shape[0], 4))
    tr = np.trace(m, axis1=1, axis2=2)
    diag = np.stack([m[:, 0, 0], m[:, 1, 1], m[:, 2, 2], tr], axis=1)
    pick = np.argmax(diag, axis=1)
    for n in range(m.shape[0]):
        a = m[n]
        k = pick[n]
        if k == 3:
            t = np.sqrt(1.0 + tr[n]) * 2.0
            q = [(a[2, 1] - a[1, 2]) / t, (a[0, 2] - a[2, 0]) / t, (a[1, 0] - a[0, 1]) / t, 0.25 * t]
        elif k == 0:
            t = np.sqrt(1.0 + a[0, 0] - a[1, 1] - a[2, 2]) * 2.0
            q = [0.25 * t, (a[0, 1] + a[1, 0]) / t, (a[0, 2] + a[2, 0]) / t, (a[2, 1] - a[1, 2]) / t]
        elif k == 1:
            t = np.sqrt(1.0 - a[0, 0] + a[1, 1] - a[2, 2]) * 2.0
            q = [(a[0, 1] + a[1, 0]) / t, 0.25 * t, (a[1, 2] + a[2, 1]) / t, (a[0, 2] - a[2, 0]) / t]
        else:
            t = np.sqrt(1.0 - a[0, 0] - a[1, 1] + a[2, 2]) * 2.0
            q = [(a[0, 2] + a[2, 0]) / t, (a[1, 2] + a[2, 1]) / t, 0.25 * t, (a[1, 0] - a[0, 1]) / t]
        out[n] = q
    out /= np.linalg.norm(out, axis=1, keepdims=True)
    out[out[:, 3] < 0] *= -1.0
    return out.reshape(R.shape[:-2] + (4,))


def rotation_from_euler(angles: ArrayLike, degrees: bool = False) -> FloatArray:
    r"""Rotation matrix ``R = Euler(alpha, beta, gamma)`` of Eq. 17.

    Parameters
    ----------
    angles : array_like, shape (..., 3)
        ``(alpha, beta, gamma)``, radians unless ``degrees=True``.
    degrees : bool
        Interpret ``angles`` in degrees.

    Returns
    -------
    ndarray, shape (..., 3, 3)

    Notes
    -----
    .. math::
        R = \begin{bmatrix}
        c\beta c\gamma & s\alpha s\beta c\gamma - c\alpha s\gamma & c\alpha s\beta c\gamma + s\alpha s\gamma\\
        c\beta s\gamma & c\alpha c\gamma + s\alpha s\beta s\gamma & -s\alpha c\gamma + c\alpha s\beta s\gamma\\
        -s\beta & s\alpha c\beta & c\alpha c\beta \end{bmatrix}
        = R_z(\gamma) R_y(\beta) R_x(\alpha)

    References
    ----------
    Zheng et al. (2023), Eq. 17.
    """
    ang = np.asarray(angles, dtype=float)
    if ang.shape[-1:] != (3,):
        raise ValueError(f"angles must have shape (..., 3) = (alpha, beta, gamma); got {ang.shape}")
    if degrees:
        ang = np.radians(ang)
    ca, cb, cg = np.cos(ang[..., 0]), np.cos(ang[..., 1]), np.cos(ang[..., 2])
    sa, sb, sg = np.sin(ang[..., 0]), np.sin(ang[..., 1]), np.sin(ang[..., 2])
    r = np.empty(ang.shape[:-1] + (3, 3))
    r[..., 0, 0] = cb * cg
    r[..., 0, 1] = sa * sb * cg - ca * sg
    r[..., 0, 2] = ca * sb * cg + sa * sg
    r[..., 1, 0] = cb * sg
    r[..., 1, 1] = ca * cg + sa * sb * sg
    r[..., 1, 2] = -sa * cg + ca * sb * sg
    r[..., 2, 0] = -sb
    r[..., 2, 1] = sa * cb
    r[..., 2, 2] = ca * cb
    return r


def euler_from_rotation(R: ArrayLike, degrees: bool = False) -> FloatArray:
    r"""Euler angles ``(alpha, beta, gamma)`` of Eq. 17 from a rotation matrix.

    ``beta = -asin(R31)`` in ``[-pi/2, pi/2]``, ``alpha = atan2(R32, R33)``,
    ``gamma = atan2(R21, R11)``; unique away from ``|beta| = pi/2``.

    Parameters
    ----------
    R : array_like, shape (..., 3, 3)
    degrees : bool
        Return degrees instead of radians.

    Returns
    -------
    ndarray, shape (..., 3)

    References
    ----------
    Zheng et al. (2023), Eq. 17 (inverted).
    """
    R = np.asarray(R, dtype=float)
    beta = -np.arcsin(np.clip(R[..., 2, 0], -1.0, 1.0))
    alpha = np.arctan2(R[..., 2, 1], R[..., 2, 2])
    gamma = np.arctan2(R[..., 1, 0], R[..., 0, 0])
    out = np.stack([alpha, beta, gamma], axis=-1)
    return np.degrees(out) if degrees else out


def dual_quaternion_multiply(u1: ArrayLike, u2: ArrayLike) -> FloatArray:
    r"""Product of dual quaternions (Eq. 5), each ``(..., 8)`` ordered ``(q_r, q_d)``, vector first.

    Notes
    -----
    .. math:: [q_{r1}, q_{d1}][q_{r2}, q_{d2}] = [q_{r1} q_{r2},\; q_{r1} q_{d2} + q_{d1} q_{r2}]

    References
    ----------
    Zheng et al. (2023), Eq. 5.
    """
    u1 = _as_dq(u1, "u1")
    u2 = _as_dq(u2, "u2")
    r1, d1 = u1[..., :4], u1[..., 4:]
    r2, d2 = u2[..., :4], u2[..., 4:]
    real = quaternion_multiply(r1, r2)
    dual = quaternion_multiply(r1, d2) + quaternion_multiply(d1, r2)
    return np.concatenate([real, dual], axis=-1)


def dual_quaternion_conjugate(u: ArrayLike) -> FloatArray:
    r"""Quaternion conjugate ``u* = [q_r*, q_d*]`` (Sec. 3.1); order ``(q_r, q_d)``, vector first.

    References
    ----------
    Zheng et al. (2023), Sec. 3.1, before Eq. 7.
    """
    u = _as_dq(u, "u")
    return np.concatenate([quaternion_conjugate(u[..., :4]), quaternion_conjugate(u[..., 4:])], axis=-1)


def dual_quaternion_dual_conjugate(u: ArrayLike) -> FloatArray:
    r"""Dual conjugate ``bar(u) = [q_r, -q_d]`` (Sec. 3.1); order ``(q_r, q_d)``, vector first.

    References
    ----------
    Zheng et al. (2023), Sec. 3.1, before Eq. 7.
    """
    u = _as_dq(u, "u").copy()
    u[..., 4:] *= -1.0
    return u


def dual_quaternion_compound_conjugate(u: ArrayLike) -> FloatArray:
    r"""Compound conjugate ``bar(u)* = [q_r*, -q_d*]`` (Eq. 7); order ``(q_r, q_d)``, vector first.

    References
    ----------
    Zheng et al. (2023), Eq. 7.
    """
    return dual_quaternion_dual_conjugate(dual_quaternion_conjugate(u))


def dual_quaternion_norm(u: ArrayLike) -> FloatArray:
    r"""Dual-number norm of a dual quaternion (Eq. 9).

    Parameters
    ----------
    u : array_like, shape (..., 8)
        ``(q_r1, q_r2, q_r3, q_r0, q_d1, q_d2, q_d3, q_d0)``.

    Returns
    -------
    ndarray, shape (..., 2)
        ``(real, dual)`` parts of :math:`\|u\|`.

    Notes
    -----
    .. math:: \|u\| = \left[\|q_r\|,\; \frac{q_d q_r^* + q_r q_d^*}{2\|q_r\|}\right]

    ``q_d q_r* + q_r q_d*`` is the real scalar ``2 Re(q_d q_r*) = 2 q_r . q_d``.

    References
    ----------
    Zheng et al. (2023), Eq. 9.
    """
    u = _as_dq(u, "u")
    nr = quaternion_norm(u[..., :4])
    s = quaternion_multiply(u[..., 4:], quaternion_conjugate(u[..., :4])) + quaternion_multiply(
        u[..., :4], quaternion_conjugate(u[..., 4:])
    )
    return np.stack([nr, s[..., 3] / (2.0 * nr)], axis=-1)


def unit_dual_quaternion_residual(u: ArrayLike) -> FloatArray:
    r"""Residuals of the unit constraints (Eqs. 11, 24): ``(||q_r||^2 - 1, q_r . q_d)``.

    Parameters
    ----------
    u : array_like, shape (..., 8)
        ``(q_r, q_d)``, vector parts first.

    Returns
    -------
    ndarray, shape (..., 2)

    References
    ----------
    Zheng et al. (2023), Eqs. 11 and 24.
    """
    u = _as_dq(u, "u")
    return np.stack([np.sum(u[..., :4] ** 2, axis=-1) - 1.0, np.sum(u[..., :4] * u[..., 4:], axis=-1)], axis=-1)


def dual_quaternion_from_pose(P: ArrayLike, R: ArrayLike) -> FloatArray:
    r"""Unit dual quaternion ``x = (q_r, q_d)`` of a pose (Eqs. 15, 20, 21).

    Parameters
    ----------
    P : array_like, shape (..., 3)
        Position of the platform origin in the base frame, mm.
    R : array_like, shape (..., 3, 3)
        Rotation, platform to base.

    Returns
    -------
    ndarray, shape (..., 8)
        ``(q_r1, q_r2, q_r3, q_r0, q_d1, q_d2, q_d3, q_d0)`` with ``q_r0 >= 0`` and
        ``q_d = P q_r / 2`` (so ``P = 2 q_d q_r*``, the sign the expansion of Eq. 21 implies).

    Notes
    -----
    .. math:: q_d = \tfrac12 [P, 0]\, q_r

    References
    ----------
    Zheng et al. (2023), Eqs. 15, 20, 21, 24.
    """
    P = np.asarray(P, dtype=float)
    if P.shape[-1:] != (3,):
        raise ValueError(f"P must have shape (..., 3); got {P.shape}")
    qr = quaternion_from_rotation(R)
    Pq = np.concatenate([P, np.zeros(P.shape[:-1] + (1,))], axis=-1)
    qd = 0.5 * quaternion_multiply(Pq, qr)
    return np.concatenate(np.broadcast_arrays(qr, qd), axis=-1)


def pose_from_dual_quaternion(x: ArrayLike) -> tuple[FloatArray, FloatArray]:
    r"""Pose ``(P, R)`` of a dual quaternion ``x = (q_r, q_d)`` (Eqs. 20, 21).

    ``q_r`` is normalised before use; ``P = Im(2 q_d q_r*) / ||q_r||^2``.

    Parameters
    ----------
    x : array_like, shape (..., 8)
        ``(q_r1, q_r2, q_r3, q_r0, q_d1, q_d2, q_d3, q_d0)``.

    Returns
    -------
    P : ndarray, shape (..., 3)
        Position, mm.
    R : ndarray, shape (..., 3, 3)
        Rotation, platform to base (Eq. 20).

    References
    ----------
    Zheng et al. (2023), Eqs. 20, 21.
    """
    x = _as_dq(x)
    qr, qd = x[..., :4], x[..., 4:]
    n2 = np.sum(qr * qr, axis=-1, keepdims=True)
    P = 2.0 * quaternion_multiply(qd, quaternion_conjugate(qr))[..., :3] / n2
    R = rotation_from_quaternion(qr / np.sqrt(n2))
    return P, R


def dual_part_eq48(P: ArrayLike, q_r: ArrayLike) -> FloatArray:
    r"""Dual part ``q_d`` from position and ``q_r`` exactly as Eq. 48 prints it.

    Parameters
    ----------
    P : array_like, shape (..., 3)
        ``(P_x, P_y, P_z)``, mm.
    q_r : array_like, shape (..., 4)
        ``(q_r1, q_r2, q_r3, q_r0)``.

    Returns
    -------
    ndarray, shape (..., 4)
        ``(q_d1, q_d2, q_d3, q_d0)`` as printed.

    Notes
    -----
    .. math::
        q_{d0} &= (q_{r1}P_x + q_{r2}P_y + q_{r3}P_z)/2\\
        q_{d1} &= (-q_{r0}P_x - q_{r3}P_y + q_{r2}P_z)/2\\
        q_{d2} &= (q_{r3}P_x - q_{r0}P_y - q_{r1}P_z)/2\\
        q_{d3} &= (-q_{r2}P_x + q_{r1}P_y - q_{r0}P_z)/2

    This equals ``-P q_r / 2``: the opposite sign of :func:`dual_quaternion_from_pose`. Both give
    unit dual quaternions; the printed one corresponds to ``P = -2 q_d q_r*``.

    References
    ----------
    Zheng et al. (2023), Eq. 48.
    """
    P = np.asarray(P, dtype=float)
    q = _as_quat(q_r, "q_r")
    px, py, pz = P[..., 0], P[..., 1], P[..., 2]
    q1, q2, q3, q0 = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    return np.stack(
        [
            (-q0 * px - q3 * py + q2 * pz) / 2,
            (q3 * px - q0 * py - q1 * pz) / 2,
            (-q2 * px + q1 * py - q0 * pz) / 2,
            (q1 * px + q2 * py + q3 * pz) / 2,
        ],
        axis=-1,
    )


def transform_point(x: ArrayLike, a: ArrayLike) -> FloatArray:
    r"""Base-frame image of a platform point by the dual quaternion ``x`` (Eq. 21).

    Computes the dual part of ``u [1, a] bar(u)*`` literally with :func:`dual_quaternion_multiply`.

    Parameters
    ----------
    x : array_like, shape (..., 8)
        Unit dual quaternion ``(q_r, q_d)``, vector parts first.
    a : array_like, shape (..., 3)
        Point in platform coordinates, mm.

    Returns
    -------
    ndarray, shape (..., 3)
        ``2 Im(q_d q_r*) + q_r a q_r*``.

    References
    ----------
    Zheng et al. (2023), Eq. 21.
    """
    x = _as_dq(x)
    a = np.asarray(a, dtype=float)
    one = np.zeros(a.shape[:-1] + (8,))
    one[..., 3] = 1.0
    one[..., 4:7] = a
    out = dual_quaternion_multiply(dual_quaternion_multiply(x, one), dual_quaternion_compound_conjugate(x))
    return out[..., 4:7]
