"""The orientation capability psi* on a Fibonacci sphere of axes, with certified bounds (see :mod:`isolator.reach`)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..checks import check_array
from ..geometry import Geometry, check_geometry
from ..kinematics import SINGULAR_INVERSE_CONDITION, inverse_condition, leg_lengths, line_jacobian
from ..workspace import fibonacci_directions
from .cells import _check_position, _positive_int, check_leg_range, rotations_deg

FloatArray = NDArray[np.float64]

__all__ = ["Capability", "fibonacci_axes", "covering_radius_deg", "orientation_capability"]


def fibonacci_axes(n: int) -> FloatArray:
    """``n`` unit axes of the Fibonacci (golden-angle) sphere, (n, 3), deterministic."""
    n = _positive_int(n, "n_axes", 4)
    return fibonacci_directions(n)


def covering_radius_deg(axes: ArrayLike) -> float:
    """Largest angle from a direction of the sphere to its nearest axis, degrees (exact: spherical Voronoi vertices)."""
    from scipy.spatial import SphericalVoronoi

    u = check_array(axes, "axes", (None, 3))
    sv = SphericalVoronoi(u / np.linalg.norm(u, axis=1, keepdims=True))
    v = sv.vertices / np.linalg.norm(sv.vertices, axis=1, keepdims=True)
    return float(np.degrees(np.arccos(np.clip((v @ u.T).max(axis=1), -1.0, 1.0)).max()))


@dataclass(frozen=True, eq=False)
class Capability:
    """Orientation capability at one position (:func:`orientation_capability`).

    Attributes
    ----------
    capability_deg : float
        Min over the sampled axes of the first unreachable angle (bisected): an upper bound of ``psi*``.
    capability_low_deg : float
        Certified lower bound of ``psi*`` (margins, scan step, axes' covering radius).
    singular_free_deg : float
        Largest scanned angle up to which every sampled rotation is reachable and regular with the
        determinant sign of the identity (0 if the identity is singular); to the scan's resolution.
    axes : ndarray (n, 3)
    reach_deg : ndarray (n,)
        Per axis the first unreachable angle (``max_deg`` if none).
    regular_deg : ndarray (n,)
        Per axis the singularity-free reach (scanned up to ``capability_deg``).
    axes_resolution_deg : float
        Covering radius of the axes.
    step_deg, max_deg : float
    nominal_inverse_condition : float
        At the identity.
    """

    capability_deg: float
    capability_low_deg: float
    singular_free_deg: float
    axes: FloatArray
    reach_deg: FloatArray
    regular_deg: FloatArray
    axes_resolution_deg: float
    step_deg: float
    max_deg: float
    nominal_inverse_condition: float


def _margin(geometry: Geometry, P: FloatArray, phi: FloatArray, lo: float, hi: float) -> FloatArray:
    L = leg_lengths(geometry, P, rotations_deg(phi))
    return np.min(np.minimum(L - lo, hi - L), axis=-1)


def orientation_capability(
    geometry: Geometry,
    P: ArrayLike,
    leg_range: Sequence[float],
    *,
    n_axes: int = 2000,
    step_deg: float = 0.25,
    max_deg: float = 90.0,
    bisections: int = 30,
) -> Capability:
    r"""Orientation capability ``psi*`` at position ``P``, with certified bounds and its singularity-free part.

    Parameters
    ----------
    geometry : Geometry
    P : array_like (3,)
        Position, mm.
    leg_range : (float, float)
        Stroke, mm.
    n_axes : int
        Axes of the Fibonacci sphere (both signs of a rotation are covered: ``-n`` is on it).
    step_deg : float
        Scan step in the angle, degrees.
    max_deg : float
        Scan limit, degrees (``capability_deg == max_deg`` means "at least that").
    bisections : int
        Bisection steps on the first unreachable scan interval of each axis.

    Returns
    -------
    Capability

    Notes
    -----
    The stroke margin ``m = min_i min(l_i - l_min, l_max - l_i)`` is ``L = max_i |a_i|``-Lipschitz in the
    rotation vector (rad). Between scan samples ``t_k, t_k+1`` of a sampled axis it is at least
    ``(m_k + m_k+1 - L dt) / 2``, and at an axis within ``gamma`` (the covering radius) of it at angle ``t``
    at most ``2 L t sin(gamma / 2)`` lower: ``capability_low_deg`` is the largest scanned angle below
    which both stay non-negative.

    References
    ----------
    Zheng et al. (2023), Sec. 6, Conclusion 3; Eqs. 20, 46, 47.
    """
    check_geometry(geometry)
    P = _check_position(P)
    lo, hi = check_leg_range(leg_range)
    step, top = float(step_deg), float(max_deg)
    if not (np.isfinite(step) and step > 0 and np.isfinite(top) and step < top <= 180.0):
        raise ValueError(
            f"step_deg and max_deg must satisfy 0 < step_deg < max_deg <= 180; got {step_deg!r}, {max_deg!r}"
        )
    bisections = _positive_int(bisections, "bisections", 0)
    axes = fibonacci_axes(n_axes)
    gamma = covering_radius_deg(axes)
    t = np.arange(0.0, top + 0.5 * step, step)
    t = t[t <= top]
    m = _margin(geometry, P, axes[:, None, :] * t[None, :, None], lo, hi)  # (n, k)
    bad = m < 0
    first = np.where(bad.any(axis=1), bad.argmax(axis=1), len(t))
    reach = np.full(len(axes), top)
    cut = first < len(t)
    if np.any(first == 0):  # the identity is out of the stroke at P: no rotation ball is reachable
        zero = np.zeros(len(axes))
        inv0 = float(inverse_condition(geometry, P, np.eye(3), "scaled")[0])
        return Capability(0.0, 0.0, 0.0, axes, zero, zero, gamma, step, top, inv0)
    a, b = t[first[cut] - 1], t[first[cut]]
    for _ in range(bisections):
        mid = 0.5 * (a + b)
        ok = _margin(geometry, P, axes[cut] * mid[:, None], lo, hi) >= 0
        a, b = np.where(ok, mid, a), np.where(ok, b, mid)
    reach[cut] = b
    cap = float(reach.min())
    L = float(np.max(np.linalg.norm(geometry.a, axis=1)))
    rad = np.pi / 180.0
    between = 0.5 * (m[:, :-1] + m[:, 1:] - L * step * rad)  # lower bound on [t_k, t_k+1]
    loss = 2.0 * L * t[1:] * rad * np.sin(gamma * rad / 2.0)
    ok = np.all(between - loss[None, :] >= 0, axis=0)  # interval [t_k, t_k+1] certified on every axis
    low = float(t[int(np.argmax(~ok))]) if (~ok).any() else float(t[-1])
    # singularity-free reach: regular, same determinant sign as the identity, scanned up to cap
    tr = t[t <= cap]
    phi = axes[:, None, :] * tr[None, :, None]
    R = rotations_deg(phi)
    Pb = np.broadcast_to(P, phi.shape)
    inv, _ = inverse_condition(geometry, Pb, R, "scaled")
    sign = np.sign(np.linalg.det(line_jacobian(geometry, Pb, R, "scaled")))
    inv0 = float(inv[0, 0])
    good = (inv >= SINGULAR_INVERSE_CONDITION) & (sign == sign[0, 0])
    if inv0 < SINGULAR_INVERSE_CONDITION:
        regular = np.zeros(len(axes))
    else:
        firstbad = np.where((~good).any(axis=1), (~good).argmax(axis=1), len(tr))
        regular = np.where(firstbad < len(tr), tr[np.maximum(firstbad - 1, 0)], cap)
    return Capability(
        capability_deg=cap,
        capability_low_deg=min(low, cap),
        singular_free_deg=float(regular.min()),
        axes=axes,
        reach_deg=reach,
        regular_deg=regular,
        axes_resolution_deg=gamma,
        step_deg=step,
        max_deg=top,
        nominal_inverse_condition=inv0,
    )
