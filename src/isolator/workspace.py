r"""Random poses inside the isolator's working range, and initial guesses for forward kinematics.

A pose is accepted when it lies in the configured position box and orientation bound **and** all six
outrigger lengths (Eq. 46) lie in the operating range of Sec. 4.1 (147.1-172.9 mm by default):
rejection sampling from the uniform distribution on the box x Euler-angle cube. At every accepted
pose the condition number of the dual-quaternion Jacobian ``J(x)`` of Eq. 35 (what the solvers
factor) and of the unit-row line Jacobian (:func:`isolator.kinematics.condition_number`) are recorded.

THE pose sampler is :func:`draw_poses`: positions uniform in a box, orientations uniform in a cube of
Euler angles (Eq. 17) or of rotation vectors, with or without the leg-range filter. The timing study
(:func:`sample_poses`), the design study (:func:`isolator.design.workspace_sample`) and the conditioning
table of the singularity stage (:func:`isolator.singular.margins.conditioning_table`) all draw with it.
Conventions (units, the order of ``x``, Euler angles) are in ``docs/equations.md``.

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

from .checks import check_choice
from .geometry import Geometry, load_geometry
from .kinematics import condition_number, leg_lengths
from .model.quadratic import jacobian, quadratic_system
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
    "ORIENTATIONS",
    "PoseDraw",
    "PoseSample",
    "chunk_rng",
    "draw_poses",
    "fibonacci_directions",
    "lissajous_path",
    "quaternion_from_rotvec_deg",
    "sample_poses",
    "jacobian_condition",
    "paper_guesses",
    "perturbed_guesses",
    "euler_guess_from_dual_quaternion",
]

#: Operating range of every outrigger length, mm (Sec. 4.1; claim S4).
DEFAULT_LEG_RANGE = (147.1, 172.9)

#: Orientation parametrisations of :func:`draw_poses`.
ORIENTATIONS = ("euler", "rotation_vector")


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
        2-norm condition number of the unit-row line Jacobian at the true pose
        (:func:`isolator.kinematics.condition_number`).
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


@dataclass(frozen=True, eq=False)
class PoseDraw:
    """Poses drawn by :func:`draw_poses`.

    Attributes
    ----------
    P : ndarray (n, 3)
        Positions, mm.
    angles_deg : ndarray (n, 3)
        Euler angles of Eq. 17 (``orientation="euler"``) or rotation vectors (``"rotation_vector"``), degrees.
    R : ndarray (n, 3, 3)
        Rotations, platform to base.
    lengths : ndarray (n, 6) or None
        Leg lengths (Eq. 46), mm, when the leg-range filter was on.
    n_drawn : int
        Candidates drawn.
    """

    P: FloatArray
    angles_deg: FloatArray
    R: FloatArray
    lengths: FloatArray | None
    n_drawn: int


def quaternion_from_rotvec_deg(phi_deg: ArrayLike) -> FloatArray:
    r"""Unit quaternions ``(q1, q2, q3, q0)`` (scalar last) of rotation vectors in degrees, batched.

    Notes
    -----
    .. math:: q = (\sin(|\phi|/2)\, \hat\phi, \cos(|\phi|/2))

    References
    ----------
    Zheng et al. (2023), Eq. 20 (the rotation matrix of a unit quaternion).
    """
    phi = np.radians(np.asarray(phi_deg, dtype=float))
    th = np.linalg.norm(phi, axis=-1, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        s = np.where(th > 1e-12, np.sin(th / 2) / np.where(th > 1e-12, th, 1.0), 0.5)
    return np.concatenate([phi * s, np.cos(th / 2)], axis=-1)


def _rotations(angles_deg: FloatArray, orientation: str) -> FloatArray:
    if orientation == "euler":
        return rotation_from_euler(angles_deg, degrees=True)
    return rotation_from_quaternion(quaternion_from_rotvec_deg(angles_deg))


def draw_poses(
    rng: np.random.Generator,
    n: int,
    position_box: Mapping[str, Sequence[float]],
    orientation_bound_deg: float,
    *,
    orientation: str = "euler",
    geometry: Geometry | None = None,
    leg_range: Sequence[float] = DEFAULT_LEG_RANGE,
    batch: int = 4096,
    max_draws: int | None = None,
) -> PoseDraw:
    r"""THE pose sampler: ``n`` poses uniform in a position box x orientation cube, optionally leg-filtered.

    Parameters
    ----------
    rng : numpy.random.Generator
        Seeded generator.
    n : int
        Number of poses (>= 1).
    position_box : mapping
        ``{x: [lo, hi], y: [lo, hi], z: [lo, hi]}``, mm.
    orientation_bound_deg : float
        Half-width ``b`` of the orientation cube, degrees: ``0 < b < 90`` for Euler angles, ``0 < b <= 180``
        for rotation vectors.
    orientation : {"euler", "rotation_vector"}
        ``"euler"``: each Euler angle of Eq. 17 is ``b (2 U - 1)``; ``"rotation_vector"``: each component of
        the rotation vector is ``rng.uniform(-b, b)`` (both uniform on the cube; the two formulas keep the
        random streams of the timing/design samplers and of the singularity stage's conditioning table).
    geometry : Geometry, optional
        Leg filter on: draw ``batch`` candidates per round and keep those whose six leg lengths (Eq. 46)
        lie in ``leg_range``, until ``n`` are kept. Off (``None``): exactly ``n`` candidates in one round,
        all kept.
    leg_range : (float, float)
        ``[l_min, l_max]`` in mm (Sec. 4.1: 147.1-172.9), with the filter.
    batch : int
        Candidates per round, with the filter.
    max_draws : int, optional
        With the filter, give up after this many candidates (default ``1000 n + 10 batch``).

    Returns
    -------
    PoseDraw

    Raises
    ------
    ValueError
        Bad ``n``, box, bound, orientation or leg range, or too few candidates accepted within ``max_draws``.

    Notes
    -----
    Each round draws the positions ``lo + (hi - lo) U`` (``rng.random((m, 3))``), then the orientations
    (``(m, 3)``), so a stream is fixed by ``(seed, n, batch, filter)``.

    .. math:: l_{min} \le \|P + R a_i - b_i\| \le l_{max}, \; i = 1..6 \quad (\text{Eq. 46})

    References
    ----------
    Zheng et al. (2023), Sec. 4.1, Eqs. 17, 20, 46.
    """
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise ValueError(f"n must be a positive integer; got {n!r}")
    check_choice(orientation, "orientation", ORIENTATIONS)
    box = _box(position_box)
    bound = float(orientation_bound_deg)
    euler = orientation == "euler"
    if not (0.0 < bound < 90.0 if euler else 0.0 < bound <= 180.0):
        span = "(0, 90)" if euler else "(0, 180]"
        raise ValueError(f"orientation_bound_deg must be in {span} degrees; got {orientation_bound_deg!r}")

    def draw(m: int) -> tuple[FloatArray, FloatArray]:
        P = box[:, 0] + (box[:, 1] - box[:, 0]) * rng.random((m, 3))
        if euler:
            E = bound * (2.0 * rng.random((m, 3)) - 1.0)
        else:
            E = rng.uniform(-bound, bound, size=(m, 3))
        return P, E

    if geometry is None:
        P, E = draw(int(n))
        return PoseDraw(P=P, angles_deg=E, R=_rotations(E, orientation), lengths=None, n_drawn=int(n))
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
        P, E = draw(batch)
        L = leg_lengths(geometry, P, _rotations(E, orientation))
        ok = np.all((L >= lo) & (L <= hi), axis=1)
        drawn += batch
        Ps.append(P[ok])
        Es.append(E[ok])
        Ls.append(L[ok])
        kept += int(ok.sum())
    P = np.concatenate(Ps)[:n]
    E = np.concatenate(Es)[:n]
    return PoseDraw(P=P, angles_deg=E, R=_rotations(E, orientation), lengths=np.concatenate(Ls)[:n], n_drawn=int(drawn))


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

    :func:`draw_poses` with Euler angles and the leg filter on, plus the condition numbers of ``J(x)``
    (Eq. 35) and of the line Jacobian at each pose.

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
    d = draw_poses(rng, n, position_box, orientation_bound_deg, orientation="euler", geometry=g,
                   leg_range=leg_range, batch=batch, max_draws=max_draws)
    x = dual_quaternion_from_pose(d.P, d.R)
    Q, _ = quadratic_system(g, d.lengths[0])
    return PoseSample(
        P=d.P,
        euler_deg=d.angles_deg,
        R=d.R,
        x=x,
        lengths=d.lengths,
        cond_dq=jacobian_condition(Q, x),
        cond_line=condition_number(g, d.P, d.R, "unit")[0],
        n_drawn=d.n_drawn,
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


def lissajous_path(
    position_box: Mapping[str, Sequence[float]],
    orientation_bound_deg: float,
    n: int = 1000,
    rate_hz: float = 1000.0,
    fill: float = 0.8,
) -> tuple[FloatArray, FloatArray]:
    r"""A smooth trajectory through the workspace, sampled at ``rate_hz``: a Lissajous figure in all six coordinates.

    At ``t_k = k / rate_hz`` (``k = 0 .. n - 1``, seconds) the position is the box centre plus
    ``fill`` times the box half-widths times ``(sin(2 pi t), sin(4 pi t + 0.5), sin(6 pi t + 1))`` and
    the Euler angles of Eq. 17 are ``fill * orientation_bound_deg`` times ``(sin(4 pi t), sin(6 pi t +
    0.3), sin(2 pi t + 0.7))``: frequencies 1, 2, 3 Hz, one period in 1 s. The tracking case of the
    timing study and of ``bench/fk_bench.py`` (a controller's FK at 1 kHz).

    Parameters
    ----------
    position_box : mapping
        ``{x, y, z: [low, high]}``, mm.
    orientation_bound_deg : float
        Bound of each Euler angle, degrees (``(0, 90)``).
    n : int
        Samples (>= 2).
    rate_hz : float
        Sampling rate, Hz (> 0).
    fill : float
        Share of the box half-widths and of the bound the path spans (``(0, 1]``).

    Returns
    -------
    P : ndarray, shape (n, 3)
        Positions, mm.
    R : ndarray, shape (n, 3, 3)
        Rotations (Eq. 17).

    Raises
    ------
    ValueError
        A bad box, bound, ``n``, ``rate_hz`` or ``fill``; one line naming it.
    """
    box = _box(position_box)
    bound = float(orientation_bound_deg)
    if not 0.0 < bound < 90.0:
        raise ValueError(f"orientation_bound_deg must be in (0, 90) degrees; got {orientation_bound_deg!r}")
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 2:
        raise ValueError(f"n must be an integer >= 2; got {n!r}")
    if not (np.isfinite(rate_hz) and rate_hz > 0):
        raise ValueError(f"rate_hz must be finite and > 0 (Hz); got {rate_hz!r}")
    if not 0.0 < float(fill) <= 1.0:
        raise ValueError(f"fill must be in (0, 1]; got {fill!r}")
    t = np.arange(n) / float(rate_hz)
    (cx, cy, cz), (hx, hy, hz) = box.mean(axis=1), float(fill) * np.ptp(box, axis=1) / 2
    w = 2 * np.pi
    P = np.stack([cx + hx * np.sin(w * 1 * t), cy + hy * np.sin(w * 2 * t + 0.5), cz + hz * np.sin(w * 3 * t + 1.0)], 1)
    amp = float(fill) * bound
    eul = np.stack([amp * np.sin(w * 2 * t), amp * np.sin(w * 3 * t + 0.3), amp * np.sin(w * 1 * t + 0.7)], 1)
    return P, rotation_from_euler(eul, degrees=True)


def fibonacci_directions(n: int) -> FloatArray:
    """``n`` unit vectors of the Fibonacci (golden-angle) sphere, shape (n, 3), deterministic.

    The one set of directions of the code: the singular margins (position directions, rotation axes)
    and the orientation capability (rotation axes) scan it.
    """
    k = np.arange(n) + 0.5
    z = 1.0 - 2.0 * k / n
    r = np.sqrt(1.0 - z * z)
    t = np.pi * (3.0 - np.sqrt(5.0)) * k
    return np.stack([r * np.cos(t), r * np.sin(t), z], axis=1)
