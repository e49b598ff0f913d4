"""Conditioning grids over a workspace and the singularity-free component of the nominal pose (see :mod:`isolator.reach`)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..checks import check_array, check_choice
from ..geometry import Geometry, check_geometry
from ..kinematics import SINGULAR_INVERSE_CONDITION, inverse_condition, leg_lengths, line_jacobian
from .cells import KINDS, _check_position, _in_range, _positive_int, check_leg_range, rotations_deg

FloatArray = NDArray[np.float64]

__all__ = ["SectionGrid", "section_grid", "regular_component"]


@dataclass(frozen=True, eq=False)
class SectionGrid:
    """A uniform grid over a workspace's box with reachability and conditioning (:func:`section_grid`).

    Attributes
    ----------
    axes : tuple of 3 ndarrays
        Node coordinates per axis (mm for positions, degrees for rotation vectors).
    reachable : ndarray of bool (nx, ny, nz)
    inverse_condition : ndarray (nx, ny, nz)
        Of the scaled line Jacobian, NaN where not reachable.
    det_sign : ndarray of int8 (nx, ny, nz)
        Sign of its determinant (0 where not reachable).
    nominal : ndarray of int (3,)
        Index of the node nearest the nominal pose.
    nominal_inverse_condition : float
        At the nominal pose itself.
    nominal_sign : int
    """

    axes: tuple[FloatArray, FloatArray, FloatArray]
    reachable: NDArray[np.bool_]
    inverse_condition: FloatArray
    det_sign: NDArray[np.int8]
    nominal: NDArray[np.int64]
    nominal_inverse_condition: float
    nominal_sign: int


def section_grid(
    geometry: Geometry,
    kind: str,
    fixed: ArrayLike,
    leg_range: Sequence[float],
    box: ArrayLike,
    n: int,
    nominal: ArrayLike,
) -> SectionGrid:
    r"""Reachability, inverse condition and determinant sign of the scaled line Jacobian on an ``n^3`` grid.

    Parameters
    ----------
    geometry : Geometry
    kind : {"constant_orientation", "orientation"}
        Grid over positions at the rotation ``fixed`` (3, 3), or over rotation vectors (deg) at the
        position ``fixed`` (3,).
    leg_range : (float, float)
    box : array_like (3, 2)
        Grid box (nodes at its faces).
    n : int
        Nodes per axis (>= 2).
    nominal : array_like (3,)
        The nominal pose's coordinate (position, or rotation vector) in the grid's space.

    References
    ----------
    Zheng et al. (2023), Eqs. 46, 47.
    """
    check_choice(kind, "kind", KINDS[:2])
    check_geometry(geometry)
    lo, hi = check_leg_range(leg_range)
    box = check_array(box, "box", (3, 2))
    n = _positive_int(n, "n", 2)
    nominal = check_array(nominal, "nominal", (3,))
    ax = tuple(np.linspace(box[i, 0], box[i, 1], n) for i in range(3))
    pts = np.stack(np.meshgrid(*ax, indexing="ij"), axis=-1).reshape(-1, 3)
    allpts = np.vstack([pts, nominal[None]])
    if kind == "constant_orientation":
        R = check_array(fixed, "R", (3, 3))
        P, Rs = allpts, np.broadcast_to(R, (len(allpts), 3, 3))
        lim = np.ones(len(allpts), dtype=bool)
    else:
        P0 = _check_position(fixed)
        P, Rs = np.broadcast_to(P0, allpts.shape), rotations_deg(allpts)
        lim = np.linalg.norm(allpts, axis=1) <= 180.0
    if kind == "constant_orientation":
        lim &= P[:, 2] >= float(np.max(geometry.b[:, 2]))
    ok = _in_range(leg_lengths(geometry, P, Rs), lo, hi) & lim
    ok[-1] = True
    inv = np.full(len(allpts), np.nan)
    sign = np.zeros(len(allpts), dtype=np.int8)
    if ok.any():
        inv[ok] = inverse_condition(geometry, P[ok], Rs[ok], "scaled")[0]
        sign[ok] = np.sign(np.linalg.det(line_jacobian(geometry, P[ok], Rs[ok], "scaled"))).astype(np.int8)
    shape = (n, n, n)
    near = np.array([int(np.argmin(np.abs(ax[i] - nominal[i]))) for i in range(3)])
    reach = ok[:-1].reshape(shape)
    return SectionGrid(
        axes=ax,
        reachable=reach,
        inverse_condition=inv[:-1].reshape(shape),
        det_sign=np.where(reach, sign[:-1].reshape(shape), 0).astype(np.int8),
        nominal=near,
        nominal_inverse_condition=float(inv[-1]),
        nominal_sign=int(sign[-1]),
    )


def regular_component(
    reachable: ArrayLike,
    inverse_condition: ArrayLike,
    det_sign: ArrayLike,
    seed: ArrayLike,
    nominal_inverse_condition: float,
    nominal_sign: int,
) -> tuple[NDArray[np.bool_], float]:
    """The singularity-free component of the nominal pose on a grid, and its share of the reachable nodes.

    Nodes qualify when reachable, regular (inverse condition >= SINGULAR_INVERSE_CONDITION) and of the
    nominal pose's determinant sign; the component is the 6-neighbour flood fill from ``seed``. Empty
    (share 0) when the nominal pose is singular or the seed node does not qualify.

    Returns
    -------
    component : ndarray of bool, the grid's shape
    share : float
        ``component.sum() / reachable.sum()`` (0 if nothing is reachable).

    References
    ----------
    Zheng et al. (2023), Eq. 47 (singular where the Jacobian's determinant vanishes).
    """
    from scipy.ndimage import label

    reach = np.asarray(reachable, dtype=bool)
    inv = np.asarray(inverse_condition, dtype=float)
    sign = np.asarray(det_sign)
    seed = tuple(int(i) for i in np.asarray(seed).ravel())
    qualify = reach & (np.nan_to_num(inv, nan=0.0) >= SINGULAR_INVERSE_CONDITION) & (sign == int(nominal_sign))
    empty = np.zeros(reach.shape, dtype=bool)
    if not (float(nominal_inverse_condition) >= SINGULAR_INVERSE_CONDITION) or not qualify[seed]:
        return empty, 0.0
    labels, _ = label(qualify)
    comp = labels == labels[seed]
    total = int(reach.sum())
    return comp, (float(comp.sum()) / total if total else 0.0)
