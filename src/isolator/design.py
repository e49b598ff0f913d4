"""Design metrics for comparing joint layouts (issue 9).

Poses are ``(P, R)``: platform origin ``P`` in the base frame (mm, shape (3,)) and rotation ``R``
(platform to base, shape (3, 3), e.g. from Eq. 17 via
:func:`isolator.quaternion.rotation_from_euler`). Stiffness in N/mm, lengths in mm.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .geometry import Geometry
from .kinematics import leg_lengths
from .stiffness import cartesian_stiffness, line_jacobian, stiffness_ratios

__all__ = ["conditioning", "layout_metrics", "SINGULAR_INVERSE_CONDITION"]

#: Below this inverse condition number of the normalised line Jacobian a pose counts as singular.
SINGULAR_INVERSE_CONDITION = 1e-9


def conditioning(geometry: Geometry, P: Any, R: Any) -> dict[str, float]:
    r"""Distance-to-singularity measures of the normalised 6x6 line Jacobian at a pose.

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
        ``inverse_condition_number`` (0 at a singularity, 1 at best) and
        ``smallest_singular_value``.

    Notes
    -----
    The Jacobian mixes mm and dimensionless rows; the moment rows are divided by the platform
    radius :math:`r = \max_i |a_i|` so both blocks are of order one:

    .. math:: J_n = [\, e_i^T,\; ((R a_i)\times e_i)^T / r \,], \qquad
              \kappa^{-1} = \sigma_{\min}(J_n) / \sigma_{\max}(J_n)
    """
    J = line_jacobian(geometry, P, R, normalised=True)
    scale = float(np.max(np.linalg.norm(geometry.a, axis=1)))
    Jn = J.copy()
    Jn[:, 3:] /= scale
    sv = np.linalg.svd(Jn, compute_uv=False)
    return {"inverse_condition_number": float(sv[-1] / sv[0]), "smallest_singular_value": float(sv[-1])}


def _check_k_d(k_d: float | ArrayLike) -> np.ndarray:
    try:
        k = np.broadcast_to(np.asarray(k_d, dtype=float), (6,)).copy()
    except (TypeError, ValueError):
        raise ValueError(f"k_d must be a positive stiffness in N/mm (scalar or 6 values); got {k_d!r}") from None
    if not np.all(np.isfinite(k)) or np.any(k <= 0):
        raise ValueError(f"k_d must be positive and finite (N/mm); got {k.tolist()}")
    return k


def layout_metrics(
    geometry: Geometry, k_d: float | ArrayLike, workspace_poses: Sequence[tuple[ArrayLike, ArrayLike]]
) -> dict[str, Any]:
    r"""Conditioning, stiffness and leg-range figures of merit of a joint layout.

    Parameters
    ----------
    geometry : Geometry
        E.g. from :func:`isolator.geometry.layout_family`.
    k_d : float or array_like, shape (6,)
        Axial outrigger stiffness, N/mm (Eq. 45).
    workspace_poses : sequence of (P, R)
        Poses to scan (at least one): ``P`` in mm (3,), ``R`` a rotation matrix (3, 3).

    Returns
    -------
    dict
        ``inverse_condition_nominal``, ``smallest_singular_value_nominal``,
        ``singular_nominal`` (``inverse_condition_nominal < SINGULAR_INVERSE_CONDITION``),
        ``inverse_condition_min`` and ``inverse_condition_argmin`` (index into
        ``workspace_poses``), ``K_diag`` (6 floats: N/mm, N/mm, N/mm, N mm/rad x3),
        ``K_ratio_x_z`` (:math:`K_{xx}/K_{zz}` at the nominal pose), ``r_k1_eq43`` (Eq. 43 at
        ``geometry.theta_deg``), ``leg_length_nominal`` (6 floats), ``leg_length_min`` and
        ``leg_length_max`` over the poses (mm).

    Raises
    ------
    ValueError
        Empty ``workspace_poses``, a malformed pose, or non-positive ``k_d``.

    Notes
    -----
    .. math:: K = J^T \mathrm{diag}(k_d)\, J, \qquad r_{k1} = \frac{\sqrt3}{3}\cot\theta

    with :math:`J` the normalised line Jacobian at :math:`P = (0, 0, h)`, :math:`R = I`
    (no preload terms). The conditioning uses :func:`conditioning`.

    References
    ----------
    Zheng et al. (2023), Eqs. 41-43 and 46.
    """
    k = _check_k_d(k_d)
    poses = list(workspace_poses)
    if not poses:
        raise ValueError("workspace_poses must contain at least one (P, R) pose")
    P0, R0 = geometry.nominal_position, np.eye(3)
    nominal = conditioning(geometry, P0, R0)
    inv: list[float] = []
    lmin, lmax = math.inf, -math.inf
    for n, pose in enumerate(poses):
        try:
            P, R = pose
        except (TypeError, ValueError):
            raise ValueError(f"workspace_poses[{n}] must be a (P, R) pair") from None
        inv.append(conditioning(geometry, P, R)["inverse_condition_number"])
        lengths = leg_lengths(geometry, P, R)
        lmin, lmax = min(lmin, float(lengths.min())), max(lmax, float(lengths.max()))
    K = cartesian_stiffness(geometry, k, P0, R0)
    diag = np.diag(K)
    r_k1, _ = stiffness_ratios(float(geometry.theta_deg))
    i_min = int(np.argmin(inv))
    return {
        "inverse_condition_nominal": nominal["inverse_condition_number"],
        "smallest_singular_value_nominal": nominal["smallest_singular_value"],
        "singular_nominal": bool(nominal["inverse_condition_number"] < SINGULAR_INVERSE_CONDITION),
        "inverse_condition_min": float(inv[i_min]),
        "inverse_condition_argmin": i_min,
        "K_diag": tuple(float(v) for v in diag),
        "K_ratio_x_z": float(diag[0] / diag[2]),
        "r_k1_eq43": float(r_k1),
        "leg_length_nominal": tuple(float(v) for v in geometry.nominal_leg_lengths()),
        "leg_length_min": lmin,
        "leg_length_max": lmax,
    }
