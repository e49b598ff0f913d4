r"""Distances to the singular set and conditioning at random poses (Sec. 5; claims J1, Y3-Y5).

* :func:`conditioning_table`: condition numbers of the unit-row line Jacobian
  (:func:`isolator.kinematics.condition_number`) at the nominal pose, over a random workspace sample
  (:func:`isolator.workspace.draw_poses`, rotation-vector orientations), along a path and under joint
  perturbations;
* :func:`exact_random_determinants`: exact ``det J_leg`` at random rational poses;
* :func:`relation_check`: ``det J_x^q = 2^13 det J_leg`` (Eq. 47, :mod:`isolator.singular.exact`) at random poses;
* :func:`position_margin`, :func:`rotation_margin`, :func:`margins_table`: distances from a pose to the
  singular set; a pose that is itself singular (:func:`isolator.kinematics.is_singular`, THE threshold
  :data:`isolator.kinematics.SINGULAR_INVERSE_CONDITION`) has margin 0.

References
----------
Zheng et al. (2023), Sec. 5, Eqs. 46-48.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import pandas as pd
import sympy as sp
from numpy.typing import ArrayLike, NDArray

from ..geometry import Geometry
from ..kinematics import condition_number, is_singular, line_jacobian
from ..quaternion import quaternion_from_rotation, rotation_from_euler, rotation_from_quaternion
from ..workspace import draw_poses, fibonacci_directions, quaternion_from_rotvec_deg
from .exact import (
    DET_RELATION_FACTOR,
    ExactGeometry,
    dq_jacobian,
    dual_quaternions,
    exact_determinant,
    exact_number,
    line_jacobian_exact,
    rational_unit_quaternion,
)

FloatArray = NDArray[np.float64]

__all__ = [
    "conditioning_table",
    "exact_random_determinants",
    "relation_check",
    "position_margin",
    "rotation_margin",
    "margins_table",
]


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
    r"""Condition numbers of the unit-row line Jacobian (:func:`isolator.kinematics.condition_number`) per geometry.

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

    References
    ----------
    Zheng et al. (2023), Eqs. 46, 47 (the line Jacobian of the legs).
    """
    rng = np.random.default_rng(seed)
    Pt = np.asarray(test_pose["P"], dtype=float)
    Rt = rotation_from_euler(test_pose["euler_deg"], degrees=True)
    qt = quaternion_from_rotation(Rt)
    rows = []
    w = float(workspace_mm)
    sample = draw_poses(rng, samples, {"x": [-w, w], "y": [-w, w], "z": [-w, w]}, workspace_deg, orientation="rotation_vector")
    dP, Rw = sample.P, sample.R
    signs_a = rng.choice([-1.0, 1.0], size=(6, 3))
    signs_b = rng.choice([-1.0, 1.0], size=(6, 3))
    s = np.linspace(0.0, 1.0, path_points)
    Rp = rotation_from_quaternion(_slerp_identity(qt, s))
    for g in geometries:
        P0 = g.nominal_position
        c, sm = condition_number(g, P0, np.eye(3), "unit")
        rows.append((g.name, "nominal", "P=(0,0,h), R=I", 0.0, float(c), float(sm)))
        c, sm = condition_number(g, P0 + dP, Rw, "unit")
        rows += [(g.name, "workspace", "random", float(i), float(ci), float(si)) for i, (ci, si) in enumerate(zip(c, sm, strict=True))]
        c, sm = condition_number(g, np.broadcast_to(Pt, (path_points, 3)), Rp, "unit")
        rows += [(g.name, "path", "identity->test orientation at test position", float(si_), float(ci), float(mi))
                 for si_, ci, mi in zip(s, c, sm, strict=True)]
        for delta in deltas_mm:
            gp = Geometry(f"{g.name}+delta", g.a + delta * signs_a, g.b + delta * signs_b, g.h, g.u, g.d, g.s, g.theta_deg)
            for label, P, R in (("nominal", P0, np.eye(3)), ("test", Pt, Rt)):
                c, sm = condition_number(gp, P, R, "unit")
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

    References
    ----------
    Zheng et al. (2023), Eq. 47 (``det J_x^q = 2^13 det J_leg``).
    """
    rng = np.random.default_rng(seed)
    rows = []
    h = exact_number(eg.numeric.h)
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


def relation_check(geometries: Sequence[Geometry], n: int, seed: int) -> dict[str, Any]:
    """Numeric check of ``det J_x^q = 2^13 det J_line`` at ``n`` random poses per geometry.

    The error is ``|d8 - 2^13 d6| / H`` with ``H = prod_i |row_i|`` the Hadamard bound of the
    8 x 8 matrix (its rounding scale): the nearly singular table design and the exactly singular
    formula design make ``|d8|`` itself rounding-sized, so a ratio to ``|d8|`` is no test there
    (it is reported per geometry as ``median_rel_error``).

    References
    ----------
    Zheng et al. (2023), Eq. 47.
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
        d6 = np.linalg.det(line_jacobian(g, P, rotation_from_quaternion(q), "leg"))
        had = np.prod(np.linalg.norm(J8, axis=-1), axis=-1)
        diff = np.abs(d8 - DET_RELATION_FACTOR * d6)
        err = float(np.max(diff / had))
        per[g.name] = {"max_error_over_hadamard": err,
                       "median_rel_error": float(np.median(diff / np.maximum(np.abs(d8), 1e-300 + 1e-30 * had))),
                       "median_abs_det": float(np.median(np.abs(d8))), "median_hadamard": float(np.median(had))}
        worst = max(worst, err)
    return {"factor": DET_RELATION_FACTOR, "n": n, "max_rel_error": worst, "per_geometry": per,
            "scale": "max |det J_x^q - 2^13 det J_line| / prod_i |row_i(J_x^q)| (Hadamard bound, the rounding scale)"}


# ---------------------------------------------------------------------------------------------
# distances to the singular set (Y3-Y5)
# ---------------------------------------------------------------------------------------------
def _det_line(geometry: Geometry, P: ArrayLike, R: ArrayLike) -> FloatArray:
    return np.linalg.det(line_jacobian(geometry, P, R, "leg"))


def position_margin(geometry: Geometry, R: ArrayLike, P0: ArrayLike, n_directions: int, t_max: float) -> float:
    r"""Distance (mm) from ``P0`` to the nearest singular position at orientation ``R``.

    At fixed ``R`` the locus is :math:`\det J_{line}(P) = 0`, a polynomial of degree at most 3 in
    ``P`` (module Notes); along each ray ``P0 + t u`` it is a cubic in ``t`` recovered exactly (up
    to rounding) from 7 Chebyshev samples on ``[0, t_max]``; the distance is the smallest real
    root over ``n_directions`` Fibonacci directions (``0`` if ``P0`` itself is singular,
    :func:`isolator.kinematics.is_singular`; ``inf`` if no root lies within ``t_max``).

    References
    ----------
    Zheng et al. (2023), Eqs. 47, 49.
    """
    R = np.asarray(R, dtype=float)
    P0 = np.asarray(P0, dtype=float)
    U = fibonacci_directions(n_directions)
    nodes = 0.5 * t_max * (1 - np.cos(np.pi * (np.arange(7) + 0.5) / 7))
    P = P0 + nodes[None, :, None] * U[:, None, :]
    vals = _det_line(geometry, P, R)
    scale = np.max(np.abs(vals)) if np.any(vals) else 0.0
    if scale == 0.0:
        return 0.0
    if is_singular(geometry, P0, R):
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
    ``det J_leg`` is located and refined by 30 bisections (all directions at once); ``0`` if
    the pose is singular (:func:`isolator.kinematics.is_singular`), ``inf`` if no sign change is found
    (tangential zeros are not detected, so the value is an upper bound of the true margin).

    References
    ----------
    Zheng et al. (2023), Eqs. 47, 50.
    """
    R = np.asarray(R, dtype=float)
    P0 = np.asarray(P0, dtype=float)
    U = fibonacci_directions(n_directions)
    psi = np.linspace(0.0, psi_max_deg, steps)

    def det_at(angles: FloatArray, axes: FloatArray) -> FloatArray:
        Rot = rotation_from_quaternion(quaternion_from_rotvec_deg(angles[..., None] * axes))
        return _det_line(geometry, P0, Rot @ R)

    vals = det_at(np.broadcast_to(psi, (n_directions, steps)), U[:, None, :])
    scale = np.max(np.abs(vals))
    if scale == 0.0 or is_singular(geometry, P0, R):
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

    References
    ----------
    Zheng et al. (2023), Eqs. 47, 49, 50.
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
                cond, smin = condition_number(g, P0, R, "unit")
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
