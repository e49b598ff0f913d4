"""Certified volumes by adaptive cell subdivision: the constant-orientation and the orientation workspace (see :mod:`isolator.reach`)."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..checks import check_array
from ..geometry import Geometry, check_geometry
from ..kinematics import leg_lengths
from ..quaternion import rotation_from_quaternion
from ..workspace import quaternion_from_rotvec_deg

FloatArray = NDArray[np.float64]

__all__ = [
    "KINDS",
    "CellVolume",
    "check_leg_range",
    "shell_centres",
    "box_shell_class",
    "subdivide",
    "position_volume",
    "orientation_volume",
    "rotations_deg",
]

#: Kinds of the workspace stage (rows of results/workspace/summary.csv).
KINDS = ("constant_orientation", "orientation", "orientation_capability")


@dataclass(frozen=True, eq=False)
class CellVolume:
    """Volume of a set by adaptive cell subdivision with exact (certified) in/out tests.

    Attributes
    ----------
    volume : float
        Estimate: inside cells plus the final undecided cells whose centre is in the set.
    lower, upper : float
        Certified bounds: inside cells; inside plus final undecided cells.
    n_inside, n_undecided : ndarray (levels,)
        Cells classified inside / left undecided at each level.
    cell_volume : ndarray (levels,)
        Volume of one cell at each level.
    n_centre_in : int
        Final undecided cells whose centre is in the set.
    outer_box : ndarray (3, 2)
        ``[low, high]`` per axis of the inside and undecided cells: contains the set.
    inner_box : ndarray (3, 2)
        Same of the inside cells only: contained in the set's bounding box (NaN if none).
    root_box : ndarray (3, 2)
    floor_reached : bool
        Some inside/final undecided cell touches the root box's lower z face; for :func:`position_volume`
        only when that face is the base plane (the set may continue below it).
    """

    volume: float
    lower: float
    upper: float
    n_inside: NDArray[np.int64]
    n_undecided: NDArray[np.int64]
    cell_volume: FloatArray
    n_centre_in: int
    outer_box: FloatArray
    inner_box: FloatArray
    root_box: FloatArray
    floor_reached: bool


def check_leg_range(leg_range: Sequence[float]) -> tuple[float, float]:
    """``(l_min, l_max)`` in mm with ``0 < l_min < l_max``, else a one-line ``ValueError``."""
    arr = check_array(leg_range, "leg_range", (2,), unit="mm")
    lo, hi = float(arr[0]), float(arr[1])
    if not (0.0 < lo < hi):
        raise ValueError(f"leg_range must be [l_min, l_max] with 0 < l_min < l_max (mm); got {[lo, hi]}")
    return lo, hi



def _positive_int(value: int, name: str, low: int = 1) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < low:
        raise ValueError(f"{name} must be an integer >= {low}; got {value!r}")
    return int(value)


def shell_centres(geometry: Geometry, R: ArrayLike) -> FloatArray:
    r"""Centres ``c_i = b_i - R a_i`` of the six shells of the constant-orientation workspace (Eq. 46), (6, 3) mm.

    Notes
    -----
    .. math:: l_i = \|P + R a_i - b_i\| = \|P - c_i\|

    References
    ----------
    Zheng et al. (2023), Eq. 46.
    """
    R = check_array(R, "R", (3, 3))
    return check_geometry(geometry).b - geometry.a @ R.T


def box_shell_class(lo: ArrayLike, hi: ArrayLike, centres: ArrayLike, r_in: float, r_out: float) -> NDArray[np.int8]:
    """Exact class of boxes against the intersection of spherical shells: 1 inside, -1 outside, 0 undecided.

    Parameters
    ----------
    lo, hi : array_like (n, 3)
        Box corners.
    centres : array_like (m, 3)
        Shell centres; every shell has radii ``r_in <= |p - c| <= r_out`` (``r_in = 0``: a ball).

    Returns
    -------
    ndarray of int8 (n,)
        1 if the box lies in every shell, -1 if it misses one shell entirely, else 0.
    """
    lo = np.asarray(lo, dtype=float)[:, None, :]
    hi = np.asarray(hi, dtype=float)[:, None, :]
    c = np.asarray(centres, dtype=float)[None, :, :]
    near = np.linalg.norm(np.maximum(np.maximum(lo - c, c - hi), 0.0), axis=-1)
    far = np.linalg.norm(np.maximum(np.abs(c - lo), np.abs(c - hi)), axis=-1)
    inside = np.all((near >= r_in) & (far <= r_out), axis=1)
    outside = np.any((far < r_in) | (near > r_out), axis=1)
    return np.where(inside, 1, np.where(outside, -1, 0)).astype(np.int8)


def subdivide(
    classify: Callable[[FloatArray, FloatArray], NDArray[np.int8]],
    contains: Callable[[FloatArray], NDArray[np.bool_]],
    root_box: ArrayLike,
    *,
    base: int = 8,
    max_depth: int = 8,
    rel_gap: float = 0.01,
    max_cells: int = 1_000_000,
) -> CellVolume:
    """Adaptive cell subdivision: split undecided cells into 8 until the bounds are tight enough.

    Parameters
    ----------
    classify : callable
        ``classify(lo, hi)`` of boxes ``(n, 3)`` -> 1 inside / -1 outside / 0 undecided (must be certified).
    contains : callable
        ``contains(points (n, 3))`` -> bool, the set's point test (for the estimate).
    root_box : array_like (3, 2)
        ``[low, high]`` per axis; it must contain the set.
    base : int
        Cells per axis at level 0.
    max_depth : int
        Levels of halving after level 0.
    rel_gap : float
        Stop when ``(upper - lower) <= rel_gap * upper``.
    max_cells : int
        Stop before a level would hold more than this many cells.

    Returns
    -------
    CellVolume
    """
    box = check_array(root_box, "root_box", (3, 2))
    if np.any(box[:, 1] <= box[:, 0]):
        raise ValueError(f"root_box must have low < high on every axis; got {box.tolist()}")
    base, max_depth = _positive_int(base, "base"), _positive_int(max_depth, "max_depth", 0)
    max_cells = _positive_int(max_cells, "max_cells", 8)
    if not (0.0 <= float(rel_gap) < 1.0):
        raise ValueError(f"rel_gap must be in [0, 1); got {rel_gap!r}")
    size0 = (box[:, 1] - box[:, 0]) / base
    idx = np.stack(np.meshgrid(*[np.arange(base)] * 3, indexing="ij"), axis=-1).reshape(-1, 3)
    n_in, n_und, vols, in_lo, in_hi = [], [], [], [], []
    level, floor = 0, False
    children = np.stack(np.meshgrid(*[np.arange(2)] * 3, indexing="ij"), axis=-1).reshape(-1, 3)
    while True:
        h = size0 / 2.0**level
        lo = box[:, 0] + idx * h
        hi = lo + h
        cls = classify(lo, hi)
        inside, und = cls == 1, cls == 0
        n_in.append(int(inside.sum()))
        n_und.append(int(und.sum()))
        vols.append(float(np.prod(h)))
        if inside.any():
            in_lo.append(lo[inside].min(axis=0))
            in_hi.append(hi[inside].max(axis=0))
            floor = floor or bool(np.any(idx[inside, 2] == 0))
        lower = float(np.dot(n_in, vols))
        gap = n_und[-1] * vols[-1]
        if level >= max_depth or gap <= rel_gap * (lower + gap) or 8 * n_und[-1] > max_cells:
            break
        idx = (2 * idx[und][:, None, :] + children[None, :, :]).reshape(-1, 3)
        level += 1
    centre_in = int(contains(lo[und] + h / 2).sum()) if und.any() else 0
    lower = float(np.dot(n_in, vols))
    nan = np.full(3, np.nan)
    all_lo, all_hi = list(in_lo), list(in_hi)
    if und.any():  # the outer box: inside cells of every level and the final undecided cells
        all_lo.append(lo[und].min(axis=0))
        all_hi.append(hi[und].max(axis=0))
        floor = floor or bool(np.any(idx[und, 2] == 0))
    return CellVolume(
        volume=lower + centre_in * vols[-1],
        lower=lower,
        upper=lower + n_und[-1] * vols[-1],
        n_inside=np.array(n_in, dtype=np.int64),
        n_undecided=np.array(n_und, dtype=np.int64),
        cell_volume=np.array(vols),
        n_centre_in=centre_in,
        outer_box=np.stack([np.min(all_lo, axis=0), np.max(all_hi, axis=0)], axis=1)
        if all_lo
        else np.stack([nan, nan], 1),
        inner_box=np.stack([np.min(in_lo, axis=0), np.max(in_hi, axis=0)], axis=1)
        if in_lo
        else np.stack([nan, nan], 1),
        root_box=box,
        floor_reached=floor,
    )


def _in_range(L: FloatArray, lo: float, hi: float) -> NDArray[np.bool_]:
    return np.all((L >= lo) & (L <= hi), axis=-1)


def position_volume(geometry: Geometry, R: ArrayLike, leg_range: Sequence[float], **options: float) -> CellVolume:
    r"""Constant-orientation workspace at rotation ``R``: certified volume (mm^3), bounding box, height range.

    Parameters
    ----------
    geometry : Geometry
    R : array_like (3, 3)
        Platform rotation (e.g. Eq. 17 of Euler angles, :func:`isolator.quaternion.rotation_from_euler`).
    leg_range : (float, float)
        Stroke ``[l_min, l_max]``, mm (Sec. 4.1).
    **options
        ``base``, ``max_depth``, ``rel_gap``, ``max_cells`` of :func:`subdivide`.

    Returns
    -------
    CellVolume
        In mm^3 and mm; the set is ``{P : P_z >= max_i b_iz, l_min <= ||P - c_i|| <= l_max}``.

    Notes
    -----
    .. math:: l_{min} \le \|P + R a_i - b_i\| \le l_{max}, \quad i = 1..6 \quad (\text{Eq. 46})

    References
    ----------
    Zheng et al. (2023), Sec. 4.1, Eq. 46.
    """
    lo, hi = check_leg_range(leg_range)
    c = shell_centres(geometry, R)
    floor = float(np.max(geometry.b[:, 2]))
    box = np.stack([np.max(c - hi, axis=0), np.min(c + hi, axis=0)], axis=1)
    box[2, 0] = max(box[2, 0], floor)
    if np.any(box[:, 1] <= box[:, 0]):
        raise ValueError(f"leg_range {[lo, hi]} mm: the six outer spheres do not intersect above the base")

    def contains(P: FloatArray) -> NDArray[np.bool_]:
        return _in_range(np.linalg.norm(P[:, None, :] - c[None], axis=-1), lo, hi)

    out = subdivide(lambda a, b: box_shell_class(a, b, c, lo, hi), contains, box, **options)
    return replace(out, floor_reached=bool(out.floor_reached and box[2, 0] == floor))


def rotations_deg(phi_deg: ArrayLike) -> FloatArray:
    """Rotation matrices of rotation vectors in degrees, batched (Eq. 20 of the unit quaternion)."""
    return rotation_from_quaternion(quaternion_from_rotvec_deg(phi_deg))


def _check_position(P: ArrayLike) -> FloatArray:
    return check_array(P, "P", (3,), unit="mm")


def orientation_volume(geometry: Geometry, P: ArrayLike, leg_range: Sequence[float], **options: float) -> CellVolume:
    r"""Orientation workspace at position ``P``: certified volume in rotation-vector coordinates (deg^3).

    Parameters
    ----------
    geometry : Geometry
    P : array_like (3,)
        Platform position, mm.
    leg_range : (float, float)
        Stroke, mm.
    **options
        Of :func:`subdivide`.

    Returns
    -------
    CellVolume
        In deg^3 and degrees; the set is ``{phi : |phi| <= 180 deg, every leg in the stroke}``.

    Notes
    -----
    A cell of centre ``phi_c`` and half-diagonal ``rho`` (rad) is inside if every
    ``l_i(phi_c) -+ |a_i| rho`` is in the stroke and the cell in the ball ``|phi| <= 180``; outside if
    some ``l_i(phi_c) + |a_i| rho < l_min`` or ``l_i(phi_c) - |a_i| rho > l_max`` or it misses the ball.

    .. math:: |l_i(\phi_1) - l_i(\phi_2)| \le |a_i|\, |\phi_1 - \phi_2| \quad (\text{Eq. 46, 20})

    References
    ----------
    Zheng et al. (2023), Sec. 4.1, Eqs. 20, 46.
    """
    check_geometry(geometry)
    P = _check_position(P)
    lo, hi = check_leg_range(leg_range)
    La = np.linalg.norm(geometry.a, axis=1)
    origin = np.zeros((1, 3))

    def lengths(phi: FloatArray) -> FloatArray:
        return leg_lengths(geometry, P, rotations_deg(phi))

    def classify(a: FloatArray, b: FloatArray) -> NDArray[np.int8]:
        L = lengths((a + b) / 2)
        m = La * np.radians(0.5 * np.linalg.norm(b[0] - a[0]))
        ball = box_shell_class(a, b, origin, 0.0, 180.0)
        inside = np.all((L - m >= lo) & (L + m <= hi), axis=1) & (ball == 1)
        outside = np.any((L + m < lo) | (L - m > hi), axis=1) | (ball == -1)
        return np.where(inside, 1, np.where(outside, -1, 0)).astype(np.int8)

    def contains(phi: FloatArray) -> NDArray[np.bool_]:
        return _in_range(lengths(phi), lo, hi) & (np.linalg.norm(phi, axis=1) <= 180.0)

    box = np.array([[-180.0, 180.0]] * 3)
    return subdivide(classify, contains, box, **options)
