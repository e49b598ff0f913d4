"""Sampled zero sets of the locus polynomials (Figs. 12-13): grid axes, grid evaluation checked against direct
determinants of ``J_x^q`` (Eq. 47), marching cubes, and the throughput benchmark of the grid evaluator.

References
----------
Zheng et al. (2023), Sec. 5.2-5.3, Eqs. 47-50, Figs. 12-13.
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..geometry import Geometry
from ..workspace import quaternion_from_rotvec_deg
from .exact import dq_jacobian, dual_quaternions
from .locus import compile_grid_evaluator, evaluate_polynomial, polynomial_from_json

FloatArray = NDArray[np.float64]

__all__ = ["grid_axes", "sample_surface", "extract_surface", "bench_grid_eval"]


def _grid_to_variables(mode: str, X: FloatArray) -> FloatArray:
    if mode == "position":
        return X
    if mode == "rotvec_deg":
        return quaternion_from_rotvec_deg(X)
    r2 = 1.0 - np.sum(X * X, axis=-1, keepdims=True)
    return np.concatenate([X, np.sqrt(np.where(r2 >= 0, r2, np.nan))], axis=-1)


def grid_axes(box: Mapping[str, Sequence[float]] | Sequence[Sequence[float]], resolution: int) -> list[FloatArray]:
    """Three axes ``linspace(lo, hi, resolution)`` of a box ``{x: [lo, hi], y: ..., z: ...}``."""
    if resolution < 2:
        raise ValueError(f"resolution must be at least 2; got {resolution}")
    items = [box[k] for k in ("x", "y", "z")] if isinstance(box, Mapping) else list(box)
    return [np.linspace(float(lo), float(hi), int(resolution)) for lo, hi in items]


def _direct_det(geometry: Geometry, kind: str, fixed: Sequence[float], V: FloatArray) -> FloatArray:
    """Direct 8 x 8 determinants of J_x^q at the variables V (positions or quaternions)."""
    if kind == "position":
        x = dual_quaternions(V, np.asarray(fixed, dtype=float))
    else:
        x = dual_quaternions(np.asarray(fixed, dtype=float), V)
    return np.linalg.det(dq_jacobian(geometry, x))


def sample_surface(
    poly_json: Mapping[str, Any],
    geometry: Geometry,
    box: Mapping[str, Sequence[float]],
    resolution: int,
    mode: str,
    check_points: int = 200,
    seed: int = 0,
) -> dict[str, Any]:
    """Evaluate a locus on a grid, check it against direct determinants, extract its zero set.

    Parameters
    ----------
    poly_json : mapping
        A polynomial from :func:`polynomial_to_json`.
    geometry : Geometry
        Same joints in floating point (for the direct determinants).
    box : mapping
        ``{x: [lo, hi], y: ..., z: ...}``: mm for ``position``, degrees of the rotation vector for
        ``rotvec_deg``, quaternion-vector coordinates for ``quaternion_vector``.
    resolution : int
        Grid points per axis.
    mode : str
        See :func:`compile_grid_evaluator`.
    check_points : int
        Random grid points compared with ``numpy.linalg.det`` of ``J_x^q``.
    seed : int

    Returns
    -------
    dict
        Arrays and metadata for ``surface_<case>.npz``: ``status`` (``surface``,
        ``identically_zero``, ``no_real_zero_in_box``), ``vertices`` (n, 3) in the box units,
        ``faces`` (m, 3), ``axes``, ``check_max_rel_error``, ``eval_seconds``, ``points_per_second``.

    References
    ----------
    Zheng et al. (2023), Eqs. 47, 49, 50, Figs. 12-13.
    """
    axes = grid_axes(box, resolution)
    meta: dict[str, Any] = {
        "case": poly_json["case"],
        "geometry": poly_json["geometry"],
        "kind": poly_json["kind"],
        "mode": mode,
        "fixed": np.asarray(poly_json["fixed_float"], dtype=float),
        "axis_x": axes[0],
        "axis_y": axes[1],
        "axis_z": axes[2],
        "units": "mm" if mode == "position" else ("deg (rotation vector)" if mode == "rotvec_deg" else "quaternion vector part"),
        "level": 0.0,
    }
    empty = {"vertices": np.zeros((0, 3)), "faces": np.zeros((0, 3), dtype=np.int64)}
    if poly_json["identically_zero"]:
        return {**meta, **empty, "status": "identically_zero", "check_max_rel_error": np.nan, "eval_seconds": 0.0,
                "points_per_second": np.nan, "note": "det(J_x^q) vanishes identically: every point of the box is singular"}
    e, c = polynomial_from_json(poly_json)
    f = compile_grid_evaluator(e, c, mode)
    f(axes[0][:2], axes[1][:2], axes[2][:2])  # compile
    t0 = time.perf_counter()
    vals = f(*axes)
    dt = time.perf_counter() - t0
    rng = np.random.default_rng(seed)
    idx = np.column_stack([rng.integers(0, resolution, check_points) for _ in range(3)])
    Xc = np.column_stack([axes[k][idx[:, k]] for k in range(3)])
    V = _grid_to_variables(mode, Xc)
    ok = np.all(np.isfinite(V), axis=1)
    direct = _direct_det(geometry, poly_json["kind"], poly_json["fixed_float"], V[ok])
    fast = vals[idx[ok, 0], idx[ok, 1], idx[ok, 2]]
    scale = evaluate_polynomial(e, c, V[ok], absolute=True)
    rel = float(np.max(np.abs(fast - direct) / np.maximum(scale, 1e-300))) if ok.any() else np.nan
    meta.update({"check_max_rel_error": rel, "eval_seconds": dt, "points_per_second": vals.size / dt})
    verts, faces, status = extract_surface(vals, axes)
    note = {
        "surface": "zero level set by marching cubes",
        "no_real_zero_in_box": "det(J_x^q) keeps one sign on the grid: no real zero set in the box at this resolution",
    }[status]
    return {**meta, "vertices": verts, "faces": faces, "status": status, "note": note}


def extract_surface(values: ArrayLike, axes: Sequence[ArrayLike], level: float = 0.0) -> tuple[FloatArray, NDArray[np.int64], str]:
    """Zero level set of sampled values by ``skimage.measure.marching_cubes``.

    Returns ``(vertices in axis units, faces, status)``; status ``no_real_zero_in_box`` (empty
    arrays) when the finite values do not change sign across ``level``.
    """
    from skimage.measure import marching_cubes

    v = np.asarray(values, dtype=float)
    finite = np.isfinite(v)
    if not finite.any() or not (np.nanmin(v[finite]) < level < np.nanmax(v[finite])):
        return np.zeros((0, 3)), np.zeros((0, 3), dtype=np.int64), "no_real_zero_in_box"
    scale = np.nanmax(np.abs(v[finite]))
    vv = np.where(finite, v / scale, np.nanmax(v[finite]) / scale)
    spacing = tuple(float(a[1] - a[0]) for a in axes)
    verts, faces, _, _ = marching_cubes(vv, level=level / scale, spacing=spacing, allow_degenerate=False)
    verts = verts + np.array([float(a[0]) for a in axes])
    return verts, faces.astype(np.int64), "surface"


def bench_grid_eval(poly_json: Mapping[str, Any], geometry: Geometry, box: Mapping[str, Sequence[float]], resolution: int,
                    mode: str, repeats: int = 3, det_points: int | None = None) -> dict[str, Any]:
    """Throughput of the compiled grid evaluator versus batched ``numpy.linalg.det`` of ``J_x^q``
    at the same grid points (same run).

    Returns a dict with ``points``, ``poly_points_per_second`` (best of ``repeats``),
    ``det_points_per_second`` (building ``J_x^q`` and its determinant) and their ratio.
    """
    axes = grid_axes(box, resolution)
    e, c = polynomial_from_json(poly_json)
    t0 = time.perf_counter()
    f = compile_grid_evaluator(e, c, mode)
    f(axes[0][:2], axes[1][:2], axes[2][:2])
    compile_s = time.perf_counter() - t0
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        vals = f(*axes)
        best = min(best, time.perf_counter() - t0)
    n = vals.size
    X = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    if det_points is not None:
        X = X[:det_points]
    t0 = time.perf_counter()
    V = _grid_to_variables(mode, X)
    d = _direct_det(geometry, poly_json["kind"], poly_json["fixed_float"], V)
    det_s = time.perf_counter() - t0
    import numba

    return {
        "case": poly_json["case"],
        "geometry": poly_json["geometry"],
        "mode": mode,
        "points": int(n),
        "threads": int(numba.get_num_threads()),
        "compile_seconds": compile_s,
        "poly_seconds": best,
        "poly_points_per_second": n / best,
        "det_points": int(X.shape[0]),
        "det_seconds": det_s,
        "det_points_per_second": X.shape[0] / det_s,
        "speedup": (n / best) / (X.shape[0] / det_s),
        "finite_det_values": int(np.isfinite(d).sum()),
    }
