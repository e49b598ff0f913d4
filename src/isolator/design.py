"""Design metrics for comparing joint layouts (issue 9): the layout sweep, the recommendation, conditioning maps.

Poses are ``(P, R)``: platform origin ``P`` in the base frame (mm) and rotation ``R`` (platform to base,
e.g. from Eq. 17 via :func:`isolator.quaternion.rotation_from_euler`); stiffness in N/mm, lengths in mm
(``docs/equations.md``). Conditioning is that of the scaled line Jacobian and "singular" is THE test of
:mod:`isolator.kinematics` (:data:`isolator.kinematics.SINGULAR_INVERSE_CONDITION`); the workspace sample is
drawn by THE pose sampler, :func:`isolator.workspace.draw_poses`. The stage driver is
:mod:`isolator.stages.design`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from decimal import Decimal
from typing import Any

import numpy as np
import pandas as pd
from numpy.typing import ArrayLike

from .geometry import PAPER_DIMENSIONS, Geometry, layout_family, load_geometry, paper_family_parameters
from .kinematics import SINGULAR_INVERSE_CONDITION, conditioning, inverse_condition, leg_lengths
from .quaternion import rotation_from_euler
from .stiffness import cartesian_stiffness, stiffness_ratios
from .workspace import draw_poses

__all__ = [
    "SWEEP_COLUMNS",
    "conditioning_map",
    "design_grid",
    "layout_comparison",
    "layout_metrics",
    "outrigger_misalignment_deg",
    "recommend_layout",
    "recommended_config",
    "sweep_layouts",
    "workspace_sample",
]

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

    with :math:`J` the unit-row line Jacobian at :math:`P = (0, 0, h)`, :math:`R = I`
    (no preload terms). The conditioning uses :func:`isolator.kinematics.conditioning`.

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


# ---------------------------------------------------------------------------------------------
# the design study (issue 9): sweep of the layout family, recommendation, conditioning maps
# ---------------------------------------------------------------------------------------------

#: Columns of ``results/design/sweep.csv`` (one row per layout; units in the names).
SWEEP_COLUMNS = (
    "theta_deg", "alpha_deg", "beta_deg", "paper_layout",
    "inverse_condition_nominal", "singular_nominal", "inverse_condition_min", "inverse_condition_median",
    "K_xx", "K_yy", "K_zz", "K_rxrx", "K_ryry", "K_rzrz",
    "K_ratio_x_z", "K_ratio_y_z", "K_balance", "r_k1_eq43", "r_k2_eq43",
    "leg_length_nominal_mm", "leg_length_min_mm", "leg_length_max_mm", "leg_elevation_deg",
    "outrigger_misalignment_deg", "joint_spacing_platform_mm", "joint_spacing_base_mm",
    "feasible", "balanced", "candidate",
)


def _linspace(spec: Mapping[str, Any]) -> np.ndarray:
    return np.linspace(float(spec["start"]), float(spec["stop"]), int(spec["num"]))


def design_grid(
    design_cfg: Mapping[str, Any], paper_theta_deg: float | None = None
) -> tuple[np.ndarray, np.ndarray, list[float]]:
    """``(alphas, betas, thetas)`` of the ``design:`` config section, degrees.

    ``alpha_deg`` and ``beta_deg`` are ``{start, stop, num}`` ranges (each value in [0, 60]);
    ``theta_deg`` is a list of outrigger angles, one shard of the sweep each, sorted, with
    ``paper_theta_deg`` (the config's ``geometry.theta_deg``) added if missing so that the
    paper's layout is a member of the sweep.
    """
    thetas = {float(t) for t in design_cfg["theta_deg"]}
    if paper_theta_deg is not None:
        thetas.add(float(paper_theta_deg))
    return _linspace(design_cfg["alpha_deg"]), _linspace(design_cfg["beta_deg"]), sorted(thetas)


def workspace_sample(workspace_cfg: Mapping[str, Any], n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    r"""``n`` seeded poses uniform in the workspace box (no leg-range filter): ``(P, R)``.

    Parameters
    ----------
    workspace_cfg : mapping
        The ``workspace:`` config section: ``position_box`` ``{x, y, z: [lo, hi]}`` in mm and
        ``orientation_bound_deg`` (each Euler angle of Eq. 17 uniform in ``[-bound, bound]``).
    n : int
        Number of poses (>= 1).
    seed : int
        Seed of :func:`numpy.random.default_rng`.

    Returns
    -------
    P : ndarray, shape (n, 3)
        Positions, mm.
    R : ndarray, shape (n, 3, 3)
        Rotations (platform to base) of Eq. 17.

    Notes
    -----
    :func:`isolator.workspace.draw_poses` with Euler angles and the leg filter off: every layout of the
    sweep is scored on the same poses; the leg lengths a layout needs to reach them are reported instead
    of filtering (:func:`sweep_layouts`).
    """
    if isinstance(n, bool) or int(n) < 1:
        raise ValueError(f"design workspace_samples must be a positive integer; got {n!r}")
    rng = np.random.default_rng(int(seed))
    d = draw_poses(rng, int(n), workspace_cfg["position_box"], float(workspace_cfg["orientation_bound_deg"]))
    return d.P, d.R


def _pair_spacings(geometry: Geometry) -> tuple[float, float]:
    """Smallest distance between two platform joints and between two base joints, mm."""
    out = []
    for pts in (geometry.a, geometry.b):
        d = np.linalg.norm(pts[:, None, :] - pts[None, :, :], axis=-1)
        out.append(float(d[np.triu_indices(6, 1)].min()))
    return out[0], out[1]


def outrigger_misalignment_deg(geometry: Geometry) -> float:
    r"""Largest angle between a leg and the outrigger direction its joint offsets assume, degrees.

    Sec. 2.2 places each joint centre at distance ``s`` from the boundary along the outrigger,
    at the angle ``theta`` to the horizontal in the joint's radial plane. At the nominal pose the
    leg from platform joint ``a_i`` to base joint ``b_i`` is straight along that direction only for
    radial legs at elevation ``theta``; this is the largest deviation over the 12 joint ends (0 for
    a consistent design; a large value means the outrigger brackets would have to be bent).
    """
    P0 = geometry.nominal_position
    t = math.radians(float(geometry.theta_deg))
    worst = 0.0
    for a, b in zip(geometry.a, geometry.b, strict=True):
        leg = b - (P0 + a)
        leg = leg / np.linalg.norm(leg)
        for p in (a, b):  # both offsets, read from the platform towards the base, point along the leg
            radial = p[:2] / max(float(np.linalg.norm(p[:2])), 1e-300)
            offset = np.array([math.cos(t) * radial[0], math.cos(t) * radial[1], -math.sin(t)])
            worst = max(worst, math.degrees(math.acos(min(1.0, max(-1.0, float(offset @ leg))))))
    return worst


def sweep_layouts(
    envelope: Mapping[str, Any],
    k_d: float,
    alphas: ArrayLike,
    betas: ArrayLike,
    theta_deg: float,
    P: ArrayLike,
    R: ArrayLike,
    min_joint_spacing_mm: float,
    balance_tolerance: float,
    max_misalignment_deg: float | None = None,
    paper_theta_deg: float = PAPER_DIMENSIONS["theta_deg"],
) -> pd.DataFrame:
    r"""Figures of merit of every layout-family member ``(alpha, beta)`` at one outrigger angle.

    Parameters
    ----------
    envelope : mapping
        ``h, u, d, s`` in mm (the ``geometry:`` config section; other keys ignored).
    k_d : float
        Axial outrigger stiffness, N/mm (Eq. 45).
    alphas, betas : array_like
        Platform and base pair half-angles of :func:`isolator.geometry.layout_family`, degrees.
    theta_deg : float
        Outrigger angle of Sec. 2.2 (joint offset direction), degrees.
    P, R : array_like, shapes (n, 3) and (n, 3, 3)
        The workspace sample (:func:`workspace_sample`), mm.
    min_joint_spacing_mm : float
        A layout is ``feasible`` if no two platform joints and no two base joints are closer.
    balance_tolerance : float
        A layout is ``balanced`` if :math:`|\max(K_{xx}, K_{yy})/K_{zz} - 1| \le` tolerance.
    max_misalignment_deg : float, optional
        If given, a feasible layout also has ``outrigger_misalignment_deg`` at most this
        (:func:`outrigger_misalignment_deg`).
    paper_theta_deg : float
        ``paper_layout`` marks ``alpha = beta = 30`` at this outrigger angle (the config's).

    Returns
    -------
    DataFrame
        One row per layout, columns :data:`SWEEP_COLUMNS`; ``candidate`` = feasible, balanced
        and not singular at the nominal pose.

    Notes
    -----
    With :math:`J_n` the scaled line Jacobian (moment columns over the platform radius) and
    :math:`J` the line Jacobian with unit leg directions at :math:`P = (0, 0, h)`, :math:`R = I`:

    .. math:: \kappa^{-1}_{\min} = \min_{poses} \sigma_{\min}(J_n)/\sigma_{\max}(J_n), \qquad
              K = J^T \mathrm{diag}(k_d) J, \qquad
              K_{balance} = \max(K_{xx}, K_{yy}) / K_{zz}

    next to Eq. 43's :math:`r_{k1} = \tfrac{\sqrt3}{3}\cot\theta`, :math:`r_{k2} = \tfrac23\cot\theta`.
    With ``h, u, d, s`` fixed, ``theta`` only moves the joint centres along the outrigger by ``s``;
    the legs' elevation (``leg_elevation_deg``, the mean angle of the legs to the horizontal at
    the nominal pose) is set by the envelope and the twist ``(alpha, beta)``.

    References
    ----------
    Zheng et al. (2023), Sec. 2.2, Eqs. 41-46.
    """
    dims = {k: float(envelope.get(k, PAPER_DIMENSIONS[k])) for k in ("h", "u", "d", "s")}
    P = np.asarray(P, dtype=float)
    R = np.asarray(R, dtype=float)
    r_k1, r_k2 = stiffness_ratios(float(theta_deg))
    pa, pb = paper_family_parameters()
    rows = []
    for al in np.asarray(alphas, dtype=float):
        for be in np.asarray(betas, dtype=float):
            g = layout_family(theta_deg=float(theta_deg), alpha_deg=float(al), beta_deg=float(be), **dims)
            inv = inverse_condition(g, P, R)[0]
            inv_nom = float(inverse_condition(g, g.nominal_position, np.eye(3))[0])
            K = np.diag(cartesian_stiffness(g, k_d, g.nominal_position, np.eye(3)))
            L = leg_lengths(g, P, R)
            w = g.nominal_position + g.a - g.b
            elev = float(np.degrees(np.arctan2(w[:, 2], np.linalg.norm(w[:, :2], axis=1))).mean())
            sp_a, sp_b = _pair_spacings(g)
            balance = float(max(K[0], K[1]) / K[2])
            mis = outrigger_misalignment_deg(g)
            feasible = bool(min(sp_a, sp_b) >= float(min_joint_spacing_mm)) and (
                max_misalignment_deg is None or mis <= float(max_misalignment_deg)
            )
            balanced = bool(abs(balance - 1.0) <= float(balance_tolerance))
            singular = bool(inv_nom < SINGULAR_INVERSE_CONDITION)
            rows.append(
                {
                    "theta_deg": float(theta_deg), "alpha_deg": float(al), "beta_deg": float(be),
                    "paper_layout": bool(np.isclose(al, pa) and np.isclose(be, pb) and np.isclose(theta_deg, paper_theta_deg)),
                    "inverse_condition_nominal": inv_nom, "singular_nominal": singular,
                    "inverse_condition_min": float(inv.min()), "inverse_condition_median": float(np.median(inv)),
                    **dict(zip(("K_xx", "K_yy", "K_zz", "K_rxrx", "K_ryry", "K_rzrz"), map(float, K), strict=True)),
                    "K_ratio_x_z": float(K[0] / K[2]), "K_ratio_y_z": float(K[1] / K[2]), "K_balance": balance,
                    "r_k1_eq43": float(r_k1), "r_k2_eq43": float(r_k2),
                    "leg_length_nominal_mm": float(g.nominal_leg_lengths().mean()),
                    "leg_length_min_mm": float(L.min()), "leg_length_max_mm": float(L.max()),
                    "leg_elevation_deg": elev, "outrigger_misalignment_deg": mis,
                    "joint_spacing_platform_mm": sp_a, "joint_spacing_base_mm": sp_b,
                    "feasible": feasible, "balanced": balanced,
                    "candidate": feasible and balanced and not singular,
                }
            )
    return pd.DataFrame(rows, columns=list(SWEEP_COLUMNS))


def recommend_layout(sweep: pd.DataFrame) -> pd.Series:
    """The recommended layout: best worst-case conditioning among the ``candidate`` rows.

    Ties (equal ``inverse_condition_min``) go to the smaller leg-length range needed over the
    workspace, then to the smaller ``(theta, alpha, beta)``, so the choice is deterministic.

    Raises
    ------
    ValueError
        No row is a candidate (the message says which condition eliminated the layouts).
    """
    cand = sweep[sweep["candidate"].astype(bool)]
    if cand.empty:
        n = len(sweep)
        raise ValueError(
            f"design: no layout of the sweep ({n} layouts) is a candidate: "
            f"{int(sweep['feasible'].sum())} feasible (joint spacing), {int(sweep['balanced'].sum())} balanced "
            f"(stiffness), {int((~sweep['singular_nominal'].astype(bool)).sum())} non-singular at the nominal pose; "
            "widen design.balance_tolerance, lower design.min_joint_spacing_mm or extend the grid"
        )
    order = cand.assign(
        _neg=-cand["inverse_condition_min"],
        _range=cand["leg_length_max_mm"] - cand["leg_length_min_mm"],
    ).sort_values(["_neg", "_range", "theta_deg", "alpha_deg", "beta_deg"], kind="mergesort")
    return order.drop(columns=["_neg", "_range"]).iloc[0]


def recommended_config(
    row: Mapping[str, Any], envelope: Mapping[str, Any], round_mm: float, leg_range_mm: Sequence[float]
) -> dict[str, Any]:
    r"""The recommended layout as a config overlay (``geometry:`` and ``workspace:`` sections).

    Parameters
    ----------
    row : mapping
        A row of the sweep (:func:`recommend_layout`).
    envelope : mapping
        ``h, u, d, s`` in mm.
    round_mm : float
        Joint coordinates are rounded to multiples of this (mm), as a drawing would give them;
        the rounded joints are what the rest of the pipeline analyses (exactly, as Rationals).
    leg_range_mm : (float, float)
        The paper layout's leg-length range (``workspace.leg_range_mm``); the recommended
        layout gets the range from its shortest nominal leg minus half that stroke to its longest
        nominal leg plus half of it (the rounded legs differ by a few hundredths of a mm).

    Returns
    -------
    dict
        ``{"geometry": {variant: custom, name: recommended, h, u, d, s, theta_deg, joints},
        "workspace": {leg_range_mm: [lo, hi]}}``, valid under the config schema.
    """
    dims = {k: float(envelope.get(k, PAPER_DIMENSIONS[k])) for k in ("h", "u", "d", "s")}
    g = layout_family(theta_deg=float(row["theta_deg"]), alpha_deg=float(row["alpha_deg"]),
                      beta_deg=float(row["beta_deg"]), **dims)
    step = float(round_mm)
    if not (math.isfinite(step) and step > 0):
        raise ValueError(f"design round_mm must be a positive length in mm; got {round_mm!r}")
    # decimals of the step itself (0.125 -> 3), so that the rounded values are exact multiples of it
    digits = max(0, -int(Decimal(repr(step)).normalize().as_tuple().exponent))

    def rnd(arr: np.ndarray) -> list[list[float]]:
        return [[round(round(float(v) / step) * step, digits) + 0.0 for v in r] for r in arr]

    a, b = rnd(g.a), rnd(g.b)
    rounded = load_geometry({"variant": "custom", "joints": {"a": a, "b": b}, "theta_deg": float(row["theta_deg"]), **dims})
    L0 = rounded.nominal_leg_lengths()
    lo, hi = (float(v) for v in leg_range_mm)
    half = 0.5 * (hi - lo)
    return {
        "geometry": {
            "variant": "custom",
            "name": "recommended",
            **dims,
            "theta_deg": float(row["theta_deg"]),
            "joints": {"a": a, "b": b},
        },
        "workspace": {"leg_range_mm": [round(float(L0.min()) - half, 3), round(float(L0.max()) + half, 3)]},
    }


def conditioning_map(geometry: Geometry, position_half_mm: float, orientation_half_deg: float, resolution: int) -> pd.DataFrame:
    r"""Inverse condition number of the scaled line Jacobian on two planes through the nominal pose.

    Parameters
    ----------
    geometry : Geometry
    position_half_mm : float
        Plane ``position``: :math:`x, y \in [-w, w]` mm at :math:`z = h`, :math:`R = I`.
    orientation_half_deg : float
        Plane ``orientation``: Euler angles (Eq. 17) :math:`\alpha, \beta \in [-w, w]` degrees,
        :math:`\gamma = 0`, at :math:`P = (0, 0, h)`.
    resolution : int
        Points per axis (>= 2).

    Returns
    -------
    DataFrame
        ``geometry, plane, u, v, inverse_condition`` (``u, v`` = x, y in mm or alpha, beta in degrees).
    """
    n = int(resolution)
    if n < 2:
        raise ValueError(f"conditioning map resolution must be >= 2; got {resolution!r}")
    wp, wo = float(position_half_mm), float(orientation_half_deg)
    out = []
    U, V = np.meshgrid(np.linspace(-wp, wp, n), np.linspace(-wp, wp, n), indexing="ij")
    P = np.stack([U, V, np.full_like(U, float(geometry.h))], axis=-1)
    inv = inverse_condition(geometry, P, np.broadcast_to(np.eye(3), U.shape + (3, 3)))[0]
    out.append(pd.DataFrame({"geometry": geometry.name, "plane": "position", "u": U.ravel(), "v": V.ravel(), "inverse_condition": inv.ravel()}))
    A, B = np.meshgrid(np.linspace(-wo, wo, n), np.linspace(-wo, wo, n), indexing="ij")
    R = rotation_from_euler(np.stack([A, B, np.zeros_like(A)], axis=-1), degrees=True)
    inv = inverse_condition(geometry, np.broadcast_to(geometry.nominal_position, A.shape + (3,)), R)[0]
    out.append(pd.DataFrame({"geometry": geometry.name, "plane": "orientation", "u": A.ravel(), "v": B.ravel(), "inverse_condition": inv.ravel()}))
    return pd.concat(out, ignore_index=True)


def layout_comparison(
    layouts: Mapping[str, Geometry], k_d: float, P: ArrayLike, R: ArrayLike
) -> pd.DataFrame:
    """Side-by-side figures of merit of named layouts (e.g. the paper's and the recommended one).

    Returns
    -------
    DataFrame
        ``quantity, unit`` and one column per layout: the outputs of :func:`layout_metrics`
        on the workspace sample ``(P, R)`` (mm, rotation matrices), K's diagonal expanded.
    """
    poses = list(zip(np.asarray(P, dtype=float), np.asarray(R, dtype=float), strict=True))
    cols: dict[str, dict[str, Any]] = {}
    for name, g in layouts.items():
        m = layout_metrics(g, k_d, poses)
        sp_a, sp_b = _pair_spacings(g)
        K = m["K_diag"]
        cols[name] = {
            "inverse_condition_nominal": m["inverse_condition_nominal"],
            "singular_nominal": m["singular_nominal"],
            "inverse_condition_min": m["inverse_condition_min"],
            "K_xx": K[0], "K_yy": K[1], "K_zz": K[2], "K_rxrx": K[3], "K_ryry": K[4], "K_rzrz": K[5],
            "K_balance": max(K[0], K[1]) / K[2],
            "leg_length_nominal_mm": float(np.mean(m["leg_length_nominal"])),
            "leg_length_min_mm": m["leg_length_min"], "leg_length_max_mm": m["leg_length_max"],
            "joint_spacing_platform_mm": sp_a, "joint_spacing_base_mm": sp_b,
        }
    units = {"K_xx": "N/mm", "K_yy": "N/mm", "K_zz": "N/mm", "K_rxrx": "N mm/rad", "K_ryry": "N mm/rad",
             "K_rzrz": "N mm/rad", "leg_length_nominal_mm": "mm", "leg_length_min_mm": "mm", "leg_length_max_mm": "mm",
             "joint_spacing_platform_mm": "mm", "joint_spacing_base_mm": "mm"}
    quantities = list(next(iter(cols.values())))
    table = {"quantity": quantities, "unit": [units.get(q, "") for q in quantities]}
    for name, c in cols.items():
        table[name] = [c[q] for q in quantities]
    return pd.DataFrame(table)
