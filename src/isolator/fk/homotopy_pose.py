r"""Pose-level helpers of the all-modes solver (:mod:`isolator.fk.homotopy`).

The architecture-singularity test (:func:`architecture_singular`), the mirror symmetry of planar-planar layouts (:func:`mirror_planes`, :func:`mirror`: the reflection of
a pose through the base plane keeps every leg length, so only one path per mirror pair is tracked), the
joint distance between poses (:func:`joint_distance`), and ``forward_kinematics(..., method="all_modes")``
(:func:`fk_all_modes`). Conventions are in ``docs/equations.md``.

References
----------
Zheng et al. (2023), Eqs. 20-22, 32, 46.
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..geometry import Geometry, check_geometry
from ..kinematics import SINGULAR_INVERSE_CONDITION, inverse_condition
from ..quaternion import pose_from_dual_quaternion, rotation_from_euler

FloatArray = NDArray[np.float64]

__all__ = ["architecture_singular", "mirror_planes", "mirror", "joint_distance", "fk_all_modes"]

_ARCH: dict[bytes, bool] = {}



def architecture_singular(geometry: Geometry, n: int = 8, seed: int = 1) -> bool:
    """Whether the scaled line Jacobian is singular (:data:`isolator.kinematics.SINGULAR_INVERSE_CONDITION`)
    at every one of ``n`` random poses near the nominal one: an architecture-singular layout.

    References
    ----------
    Zheng et al. (2023), Eq. 47.
    """
    g = check_geometry(geometry)
    k = np.ascontiguousarray(np.concatenate([g.a, g.b]), dtype=np.float64).tobytes() + bytes([n, seed])
    if k not in _ARCH:
        rng = np.random.default_rng(seed)
        P = g.nominal_position + rng.uniform(-20, 20, size=(n, 3))
        R = rotation_from_euler(rng.uniform(-10, 10, size=(n, 3)), degrees=True)
        _ARCH[k] = bool(np.all(inverse_condition(g, P, R, "scaled")[0] < SINGULAR_INVERSE_CONDITION))
    return _ARCH[k]


def mirror_planes(geometry: Geometry) -> tuple[float, float] | None:
    """``(z_a, z_b)`` if the platform joints lie in the plane ``z' = z_a`` and the base joints in ``z = z_b``.

    Then the reflection of a pose through the base plane (:func:`mirror`) is another pose with the same
    leg lengths, for complex poses too.
    """
    g = check_geometry(geometry)
    tol = 1e-9 * float(np.max(np.abs(np.concatenate([g.a, g.b]))))
    if np.ptp(g.a[:, 2]) <= tol and np.ptp(g.b[:, 2]) <= tol:
        return float(np.mean(g.a[:, 2])), float(np.mean(g.b[:, 2]))
    return None


def mirror(x: NDArray[Any], planes: tuple[float, float], L: float = 1.0) -> NDArray[Any]:
    r"""The mirror pose of roots ``x`` (n, 8) (scaled frame, ``q_d`` divided by ``L``) of a planar-planar layout.

    With ``S = diag(1, 1, -1)``: ``R' = S R S`` (``q_r' = (-q_1, -q_2, q_3, q_0)``) and
    ``P' = S P + 2 z_b e_z + 2 z_a S R e_z``, so ``P' + R' a_i = S (P + R a_i) + 2 z_b e_z`` for every
    platform joint in the plane ``z' = z_a``: the joints reflected through the base plane ``z = z_b``,
    every leg length unchanged (Eq. 46). Polynomial in ``x`` (``|q_r|^2`` as the bilinear ``q_r . q_r``),
    so it maps complex roots to roots.

    References
    ----------
    Zheng et al. (2023), Eqs. 20, 21, 46.
    """
    za, zb = planes
    qr, qd = x[:, :4], x[:, 4:] * L
    n2 = np.sum(qr * qr, axis=1)
    q1, q2, q3, q0 = qr.T
    v, w = qd[:, :3], qd[:, 3]
    # P = 2 vec(q_d conj(q_r)) / (q_r . q_r), with conj(q_r) = (-u, q0)
    u = qr[:, :3]
    P = 2.0 * (-w[:, None] * u + q0[:, None] * v - np.cross(v, u)) / n2[:, None]
    Rez = np.stack([2 * (q1 * q3 + q0 * q2), 2 * (q2 * q3 - q0 * q1), q0**2 - q1**2 - q2**2 + q3**2], 1) / n2[:, None]
    S = np.array([1.0, 1.0, -1.0])
    Pm = P * S + 2.0 * za * Rez * S
    Pm[:, 2] += 2.0 * zb
    qm = np.stack([-q1, -q2, q3, q0], 1)
    um, wm = qm[:, :3], qm[:, 3]
    qdm = 0.5 * np.concatenate([wm[:, None] * Pm + np.cross(Pm, um), -np.sum(Pm * um, axis=1)[:, None]], axis=1)
    return np.concatenate([qm, qdm / L], axis=1)


def joint_distance(geometry: Geometry, P: ArrayLike, R: ArrayLike, P_ref: ArrayLike, R_ref: ArrayLike) -> FloatArray:
    """Largest displacement of a platform joint between two poses, ``max_i |(P + R a_i) - (P_ref + R_ref a_i)|``, mm.

    Batched over the leading axes of ``P`` (..., 3) and ``R`` (..., 3, 3).

    References
    ----------
    Zheng et al. (2023), Eq. 22 (the platform joints ``P + R a_i``).
    """
    g = check_geometry(geometry)
    P, R = np.asarray(P, dtype=float), np.asarray(R, dtype=float)
    d = (P - np.asarray(P_ref, dtype=float))[..., None, :] + np.einsum("...jk,ik->...ij", R - np.asarray(R_ref), g.a)
    return np.max(np.linalg.norm(d, axis=-1), axis=-1)


def fk_all_modes(pb: Any, seed: int | None = None, cache_dir: str | os.PathLike[str] | None = None) -> Any:
    """``forward_kinematics(..., method="all_modes")``: the real mode nearest the initial guess.

    Every mode is found by :func:`assembly_modes`; the returned pose is the real mode whose platform
    joints are nearest those of the guess ``pb.x0`` (:func:`joint_distance`), and ``other_mode_mm`` /
    ``other_mode_deg`` of the :class:`~isolator.fk.result.FKResult` give the position and rotation
    distance to the nearest other real mode. No real mode: ``converged`` is False. The leg lengths are
    the same for every mode, so a length outside the stroke (:data:`isolator.workspace.DEFAULT_LEG_RANGE`)
    is stated in the message for all of them.

    References
    ----------
    Zheng et al. (2023), Eqs. 32, 46.
    """
    from dataclasses import replace

    from ..model.quadratic import residual
    from ..workspace import DEFAULT_LEG_RANGE
    from .homotopy import DEFAULT_SEED, assembly_modes
    from .result import finish, pose_errors

    am = assembly_modes(pb.g, pb.lengths, seed=DEFAULT_SEED if seed is None else seed, cache_dir=cache_dir)
    lo, hi = DEFAULT_LEG_RANGE
    stroke = (
        ""
        if np.all((pb.lengths >= lo) & (pb.lengths <= hi))
        else (f"; the lengths leave the stroke {lo:g}-{hi:g} mm of Sec. 4.1")
    )
    reals = am.real_modes
    if not reals:
        x = pb.x0[None, :]
        hist = np.max(np.abs(residual(pb.Q, pb.C, x)), axis=1)
        res = finish(pb, x, x, hist, 0, "no_real_mode", {}, "numba", note=f"all modes: {am.message}{stroke}")
        return replace(res, assembly_modes=am)
    P0, R0 = pose_from_dual_quaternion(pb.x0)
    Ps = np.array([m.P_mm for m in reals])
    Rs = np.array([m.R for m in reals])
    k = int(np.argmin(joint_distance(pb.g, Ps, Rs, P0, R0)))
    dp, dr = pose_errors(Ps, Rs, Ps[k], Rs[k])
    others = np.arange(len(reals)) != k
    j = int(np.argmin(np.where(others, joint_distance(pb.g, Ps, Rs, Ps[k], Rs[k]), np.inf))) if others.any() else -1
    o_mm, o_deg = (float(dp[j]), float(dr[j])) if j >= 0 else (float("inf"), float("inf"))
    x = reals[k].x[None, :]
    hist = np.max(np.abs(residual(pb.Q, pb.C, x)), axis=1)
    note = (f"all modes: the real mode nearest the guess of {am.n_real}; the nearest other real mode is "
            f"{o_mm:.3g} mm / {o_deg:.3g} deg away; {am.message}{stroke}")  # fmt: skip
    res = finish(pb, x, x, hist, 0, "converged", {}, "numba", note=note)
    return replace(res, other_mode_mm=o_mm, other_mode_deg=o_deg, assembly_modes=am)
