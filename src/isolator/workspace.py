r"""Random poses inside the isolator's working range, and initial guesses for forward kinematics.

A pose is accepted when it lies in the configured position box and orientation bound **and** all six
outrigger lengths (Eq. 46) lie in the operating range of Sec. 4.1 (147.1-172.9 mm by default):
rejection sampling from the uniform distribution on the box x Euler-angle cube. At every accepted
pose the condition number of the dual-quaternion Jacobian ``J(x)`` of Eq. 35 (what the solvers
factor) and of the normalised line Jacobian (:func:`isolator.stiffness.line_jacobian`) are recorded.

Conventions
-----------
Positions in mm; Euler angles ``(alpha, beta, gamma)`` by Eq. 17, degrees in the outputs;
dual quaternions ``x = (q_r1, q_r2, q_r3, q_r0, q_d1, q_d2, q_d3, q_d0)``, vector parts first,
``q_d = P q_r / 2``.

References
----------
Zheng et al. (2023), Sec. 4.1 (leg range), Sec. 4.3 (initial guess), Eqs. 17, 35, 46.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .geometry import Geometry, load_geometry
from .kinematics import leg_lengths
from .model import jacobian, quadratic_system
from .quaternion import (
    dual_quaternion_from_pose,
    euler_from_rotation,
    pose_from_dual_quaternion,
    quaternion_multiply,
    rotation_from_euler,
    rotation_from_quaternion,
)

FloatArray = NDArray[np.float64]

__all__ = [
    "DEFAULT_LEG_RANGE",
    "PoseSample",
    "chunk_rng",
    "sample_poses",
    "jacobian_condition",
    "line_jacobian_condition",
    "paper_guesses",
    "perturbed_guesses",
    "euler_guess_from_dual_quaternion",
]

#: Operating range of every outrigger length, mm (Sec. 4.1; claim S4).
DEFAULT_LEG_RANGE = (147.1, 172.9)


@dataclass(frozen=True, eq=False)
class PoseSample:
    """Accepted random poses.

    Attributes
    ----------
    P : ndarray (n, 3)
        Positions, mm.
    euler_deg : ndarray (n, 3)
        Euler angles of Eq. 17, degrees.
    R : ndarray (n, 3, 3)
    x : ndarray (n, 8)
        Dual quaternions ``(q_r, q_d)``, vector parts first.
    lengths : ndarray (n, 6)
        Leg lengths, mm (all inside the leg range).
    cond_dq : ndarray (n,)
        2-norm condition number of ``J(x)`` (Eq. 35) at the true pose.
    cond_line : ndarray (n,)
        2-norm condition number of the normalised line Jacobian at the true pose.
    n_drawn : int
        Candidates drawn (whole batches) until ``n`` were accepted.
    """

    P: FloatArray
    euler_deg: FloatArray
    R: FloatArray
    x: FloatArray
    lengths: FloatArray
    cond_dq: FloatArray
    cond_line: FloatArray
    n_drawn: int

    def __len__(self) -> int:
        return int(self.P.shape[0])


def chunk_rng(seed: int, chunk: int, n_chunks: int) -> np.random.Generator:
    """Generator of chunk ``chunk`` of ``n_chunks``: ``SeedSequence(seed).spawn(n_chunks)[chunk]``.

    Chunks are statistically independent and each is reproducible on its own.

    Raises
    ------
    ValueError
        ``chunk`` not in ``[0, n_chunks)`` or a negative seed.
    """
    if isinstance(seed, bool) or int(seed) < 0:
        raise ValueError(f"seed must be a non-negative integer; got {seed!r}")
    if not (0 <= int(chunk) < int(n_chunks)):
        raise ValueError(f"chunk must be in [0, n_chunks={n_chunks}); got {chunk!r}")
    return np.random.default_rng(np.random.SeedSequence(int(seed)).spawn(int(n_chunks))[int(chunk)])


def _box(position_box: Mapping[str, Sequence[float]]) -> FloatArray:
    try:
        box = np.array([position_box[k] for k in ("x", "y", "z")], dtype=float)
    except (KeyError, TypeError, ValueError):
        raise ValueError("position_box must map x, y, z to [low, high] in mm") from None
    if box.shape != (3, 2) or not np.all(np.isfinite(box)) or np.any(box[:, 0] >= box[:, 1]):
        raise ValueError(f"position_box must map x, y, z to [low, high] with low < high (mm); got {position_box!r}")
    return box


def jacobian_condition(Q: ArrayLike, x: ArrayLike) -> FloatArray:
    r"""2-norm condition numbers of the dual-quaternion Jacobian ``J(x) = x^T Q`` (Eq. 35), batched.

    Parameters
    ----------
    Q : array_like (8, 8, 8)
    x : array_like (..., 8)

    Returns
    -------
    ndarray (...,)
        :math:`\kappa_2(J) = \sigma_{max} / \sigma_{min}` (``inf`` where ``J`` is singular).
    """
    J = jacobian(Q, x)
    with np.errstate(divide="ignore"):
        return np.linalg.cond(J)


def line_jacobian_condition(geometry: Geometry, P: ArrayLike, R: ArrayLike) -> FloatArray:
    r"""2-norm condition numbers of the normalised line Jacobian (rows ``(e_i, (R a_i) x e_i)``), batched.

    Parameters
    ----------
    geometry : Geometry
    P : array_like (n, 3)
        mm.
    R : array_like (n, 3, 3)

    Returns
    -------
    ndarray (n,)
    """
    P = np.asarray(P, dtype=float)
    R = np.asarray(R, dtype=float)
    v = P[:, None, :] + np.einsum("njk,ik->nij", R, geometry.a) - geometry.b
    e = v / np.linalg.norm(v, axis=-1, keepdims=True)
    Ra = np.einsum("njk,ik->nij", R, geometry.a)
    Jl = np.concatenate([e, np.cross(Ra, e)], axis=-1)
    with np.errstate(divide="ignore"):
        return np.linalg.cond(Jl)


def sample_poses(
    geometry: Geometry | str | Mapping[str, Any],
    n: int,
    rng: np.random.Generator,
    position_box: Mapping[str, Sequence[float]],
    orientation_bound_deg: float,
    leg_range: Sequence[float] = DEFAULT_LEG_RANGE,
    batch: int = 4096,
    max_draws: int | None = None,
) -> PoseSample:
    r"""``n`` random poses in the working range: uniform in the box x Euler cube, kept if every leg is in range.

    Parameters
    ----------
    geometry : Geometry, str or mapping
        Joints, mm (anything :func:`isolator.geometry.load_geometry` takes).
    n : int
        Number of poses to accept (>= 1).
    rng : numpy.random.Generator
        Seeded generator (e.g. :func:`chunk_rng`).
    position_box : mapping
        ``{x: [lo, hi], y: [lo, hi], z: [lo, hi]}``, mm.
    orientation_bound_deg : float
        Each Euler angle of Eq. 17 uniform in ``[-bound, bound]`` degrees, ``0 < bound < 90``.
    leg_range : (float, float)
        ``[l_min, l_max]`` in mm (Sec. 4.1: 147.1-172.9).
    batch : int
        Candidates drawn per round.
    max_draws : int, optional
        Give up after this many candidates (default ``1000 n + 10 batch``).

    Returns
    -------
    PoseSample

    Raises
    ------
    ValueError
        Bad ``n``, box, bound or leg range, or too few candidates accepted within ``max_draws``.

    Notes
    -----
    .. math:: \|l_i\| = \|P + R a_i - b_i\|, \qquad l_{min} \le \|l_i\| \le l_{max}, \; i = 1..6

    References
    ----------
    Zheng et al. (2023), Sec. 4.1, Eqs. 17, 46.
    """
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise ValueError(f"n must be a positive integer; got {n!r}")
    g = load_geometry(geometry)
    box = _box(position_box)
    bound = float(orientation_bound_deg)
    if not (0.0 < bound < 90.0):
        raise ValueError(f"orientation_bound_deg must be in (0, 90) degrees; got {orientation_bound_deg!r}")
    lo, hi = (float(v) for v in leg_range)
    if not (0.0 < lo < hi):
        raise ValueError(f"leg_range must be [l_min, l_max] with 0 < l_min < l_max (mm); got {leg_range!r}")
    limit = max_draws if max_draws is not None else 1000 * n + 10 * batch
    Ps, Es, Ls = [], [], []
    kept = drawn = 0
    while kept < n:
        if drawn >= limit:
            raise ValueError(
                f"position_box/orientation_bound_deg/leg_range: only {kept} of {n} poses accepted in {drawn} draws"
            )
        P = box[:, 0] + (box[:, 1] - box[:, 0]) * rng.random((batch, 3))
        E = bound * (2.0 * rng.random((batch, 3)) - 1.0)
        L = leg_lengths(g, P, rotation_from_euler(E, degrees=True))
        ok = np.all((L >= lo) & (L <= hi), axis=1)
        drawn += batch
        Ps.append(P[ok])
        Es.append(E[ok])
        Ls.append(L[ok])
        kept += int(ok.sum())
    P = np.concatenate(Ps)[:n]
    E = np.concatenate(Es)[:n]
    L = np.concatenate(Ls)[:n]
    R = rotation_from_euler(E, degrees=True)
    x = dual_quaternion_from_pose(P, R)
    Q, _ = quadratic_system(g, L[0])
    return PoseSample(
        P=P,
        euler_deg=E,
        R=R,
        x=x,
        lengths=L,
        cond_dq=jacobian_condition(Q, x),
        cond_line=line_jacobian_condition(g, P, R),
        n_drawn=int(drawn),
    )


def paper_guesses(n: int, P0: ArrayLike = (9.0, 4.0, 90.0), euler0_deg: ArrayLike = (11.5, 17.0, -11.5)) -> FloatArray:
    """The fixed initial guess of Sec. 4.3 repeated ``n`` times, as dual quaternions (n, 8).

    ``P0 = (9, 4, 90)`` mm, Euler ``(11.5, 17, -11.5)`` deg (Eq. 17), ``q_d = P q_r / 2``.
    """
    x0 = dual_quaternion_from_pose(
        np.asarray(P0, dtype=float), rotation_from_euler(np.asarray(euler0_deg), degrees=True)
    )
    return np.tile(x0, (int(n), 1))


def _unit_vectors(rng: np.random.Generator, n: int) -> FloatArray:
    v = rng.normal(size=(n, 3))
    return v / np.linalg.norm(v, axis=1, keepdims=True)


def perturbed_guesses(
    P: ArrayLike, R: ArrayLike, rng: np.random.Generator, position_mm: float, orientation_deg: float
) -> tuple[FloatArray, FloatArray, FloatArray]:
    r"""Initial guesses at a fixed distance from the true poses, in random directions.

    ``P_0 = P + d u`` with ``|u| = 1`` uniform on the sphere, ``R_0 = R \exp(\phi [w]_\times)`` with
    ``w`` uniform on the sphere: the guess is exactly ``position_mm`` and ``orientation_deg`` away.

    Parameters
    ----------
    P : array_like (n, 3)
        True positions, mm.
    R : array_like (n, 3, 3)
        True rotations.
    rng : numpy.random.Generator
    position_mm : float
        ``d >= 0``, mm.
    orientation_deg : float
        ``phi`` in ``[0, 180)`` degrees.

    Returns
    -------
    x0 : ndarray (n, 8)
        Dual quaternions of the guesses.
    P0 : ndarray (n, 3)
    R0 : ndarray (n, 3, 3)

    Raises
    ------
    ValueError
        Negative ``position_mm`` or ``orientation_deg`` outside ``[0, 180)``.
    """
    P = np.asarray(P, dtype=float)
    R = np.asarray(R, dtype=float)
    d = float(position_mm)
    phi = float(orientation_deg)
    if not (d >= 0.0 and np.isfinite(d)):
        raise ValueError(f"position_mm must be finite and >= 0; got {position_mm!r}")
    if not (0.0 <= phi < 180.0):
        raise ValueError(f"orientation_deg must be in [0, 180); got {orientation_deg!r}")
    n = P.shape[0]
    u = _unit_vectors(rng, n)
    w = _unit_vectors(rng, n)
    half = np.radians(phi) / 2.0
    dq = np.concatenate([np.sin(half) * w, np.full((n, 1), np.cos(half))], axis=1)  # rotation about w by phi
    x_true = dual_quaternion_from_pose(P, R)
    qr0 = quaternion_multiply(x_true[:, :4], dq)  # R0 = R Rot(w, phi): body-frame perturbation
    R0 = rotation_from_quaternion(qr0)
    P0 = P + d * u
    return dual_quaternion_from_pose(P0, R0), P0, R0


def euler_guess_from_dual_quaternion(x0: ArrayLike) -> FloatArray:
    """``y_0 = (P, alpha, beta, gamma)`` (mm, radians, Eq. 17) of dual-quaternion guesses (n, 8) -> (n, 6)."""
    P0, R0 = pose_from_dual_quaternion(np.asarray(x0, dtype=float))
    return np.concatenate([P0, euler_from_rotation(R0)], axis=-1)
