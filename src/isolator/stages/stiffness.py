"""The stiffness stage: stiffness sizing of Sec. 4.1 (Eqs. 41-45), the Fig. 6 ratio curve, verdicts S1-S5, G1.

:func:`run` parses the stage's geometry once; the functions below take a
:class:`~isolator.geometry.Geometry`. Units: mm, N, N/mm; angles in degrees.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np
import pandas as pd
from scipy.optimize import brentq

from ..checks import check_keys
from ..geometry import PAPER_DIMENSIONS, Geometry, joints_from_formula, load_geometry
from ..ledger import PrintedComparison, Verdict, compare_printed, paper_value, under_printed
from ..stiffness import (
    cartesian_stiffness,
    leg_range_geometric,
    size_isolator,
    static_deformation,
    stiffness_ratios,
    vertical_stiffness,
)

#: Keys of the ``stiffness:`` config section.
STIFFNESS_KEYS = ("k_s", "k_m", "rated_load", "theta_sweep_deg")

__all__ = [
    "run",
    "ratio_curve",
    "stiffness_matrix_ratios",
    "balanced_angle_stiffness_matrix",
    "decide",
]


def decide(
    claim_id: str, value: Any, cmp: PrintedComparison, evidence: str, under: Mapping[str, Any] | None = None
) -> Verdict:
    """Verdict of a numeric claim from its element-wise comparison with the printed values.

    ``under`` maps an erratum reading key to the :func:`isolator.ledger.under_reading` entry of the
    claim under that reading (:func:`isolator.ledger.under_printed`).
    """
    verdict = "reproduced" if cmp.passed else "not_reproduced"
    return Verdict(claim_id, value, verdict, evidence, cmp.worst_error, cmp.worst_tolerance, dict(under or {}))



def _layout_at_angle(geometry: Geometry, theta_deg: float) -> Geometry:
    """Sec. 2.2 layout whose legs make the angle ``theta`` with the horizontal at the nominal pose.

    ``u, d, s`` come from ``geometry``; the height is adapted,
    ``h = (d - u - 2 s cos(theta)) tan(theta) + 2 s sin(theta)``, because with a fixed envelope the
    leg angle is ``atan((h - 2 s sin(theta)) / (d - u - 2 s cos(theta)))`` whatever ``theta`` the
    formulas are given. At the paper's inputs this gives h = 99.8 mm for theta = 34 deg.
    """
    dims = {k: float(getattr(geometry, k)) for k in PAPER_DIMENSIONS if k not in ("theta_deg", "h")}
    t = math.radians(theta_deg)
    h = (dims["d"] - dims["u"] - 2 * dims["s"] * math.cos(t)) * math.tan(t) + 2 * dims["s"] * math.sin(t)
    a, b = joints_from_formula(h=h, theta_deg=theta_deg, **dims)
    return Geometry("custom", a, b, theta_deg=theta_deg, h=h, **dims)


def stiffness_matrix_ratios(geometry: Geometry, theta_deg: float) -> tuple[float, float]:
    """``(K_xx / K_zz, K_yy / K_zz)`` of ``K = J^T k J`` for the layout of :func:`_layout_at_angle`.

    Parameters
    ----------
    geometry : Geometry
        Supplies the envelope ``u, d, s`` (mm).
    theta_deg : float
        Leg angle to the horizontal, degrees.

    Returns
    -------
    tuple of float

    References
    ----------
    Zheng et al. (2023), Eqs. 41-43 (compared), Sec. 2.2 (layout).
    """
    g = _layout_at_angle(geometry, theta_deg)
    K = cartesian_stiffness(g, 1.0, g.nominal_position, np.eye(3))
    return float(K[0, 0] / K[2, 2]), float(K[1, 1] / K[2, 2])


def balanced_angle_stiffness_matrix(geometry: Geometry) -> float:
    """Leg angle (deg) where ``max(K_xx, K_yy) = K_zz``: Eq. 44 decided on the stiffness matrix.

    Parameters
    ----------
    geometry : Geometry
        Supplies the envelope ``u, d, s`` (mm).

    Returns
    -------
    float

    References
    ----------
    Zheng et al. (2023), Eq. 44.
    """
    return float(brentq(lambda t: max(stiffness_matrix_ratios(geometry, t)) - 1.0, 5.0, 85.0, xtol=1e-10))


def ratio_curve(geometry: Geometry, start: float, stop: float, num: int) -> pd.DataFrame:
    """Fig. 6 data: Eq. 43 ratios and, as an independent route, those of ``K = J^T k J``.

    For each angle the layout of :func:`_layout_at_angle` is built and its stiffness matrix taken
    at the nominal pose ``P = (0, 0, h)``, ``R = I``.

    Parameters
    ----------
    geometry : Geometry
        Supplies the envelope ``u, d, s`` (mm).
    start, stop : float
        Angle range, degrees.
    num : int
        Number of angles.

    Returns
    -------
    DataFrame
        ``theta_deg, r_k1, r_k2, K_ratio_x_z, K_ratio_y_z``.

    References
    ----------
    Zheng et al. (2023), Eq. 43, Fig. 6.
    """
    th = np.linspace(start, stop, int(num))
    r1, r2 = stiffness_ratios(th)
    kx, ky = zip(*(stiffness_matrix_ratios(geometry, float(t)) for t in th), strict=True)
    return pd.DataFrame({"theta_deg": th, "r_k1": r1, "r_k2": r2, "K_ratio_x_z": kx, "K_ratio_y_z": ky})


def _check_stiffness_config(cfg: Mapping[str, Any]) -> None:
    """One-line ``ValueError`` for an unknown or missing key of the ``stiffness:`` section."""
    check_keys(cfg, STIFFNESS_KEYS, "stiffness")
    missing = [k for k in STIFFNESS_KEYS if k not in cfg]
    if missing:
        raise ValueError(f"stiffness: missing {', '.join(missing)}")
    sweep = check_keys(cfg["theta_sweep_deg"], ("start", "stop", "num"), "stiffness.theta_sweep_deg")
    if len(sweep) != 3:
        raise ValueError("stiffness.theta_sweep_deg needs start, stop and num")


def run(
    geometry: Geometry | str | Mapping[str, Any], stiffness_cfg: Mapping[str, Any], registry: Mapping[str, Any]
) -> tuple[pd.DataFrame, pd.DataFrame, list[Verdict]]:
    """The stiffness stage: Sec. 4.1 sizing (Eqs. 41-45), the Fig. 6 curve, and verdicts S1-S5 and G1.

    Parameters
    ----------
    geometry : Geometry, str or mapping
        The ``geometry:`` config section (or a variant name); parsed once by
        :func:`isolator.geometry.load_geometry`.
    stiffness_cfg : mapping
        The ``stiffness:`` config section (``k_s, k_m, rated_load, theta_sweep_deg``).
    registry : mapping
        The claims registry.

    Returns
    -------
    sizing : DataFrame
        Columns ``quantity, value, unit, source``.
    curve : DataFrame
        See :func:`ratio_curve`.
    verdicts : list of Verdict
    """
    g = load_geometry(geometry)
    _check_stiffness_config(stiffness_cfg)
    k_s, k_m, load = (float(stiffness_cfg[k]) for k in ("k_s", "k_m", "rated_load"))
    sz = size_isolator(g, k_s, k_m, load)
    theta_K = balanced_angle_stiffness_matrix(g)
    K_names = ("K_xx", "K_yy", "K_zz", "K_rxrx", "K_ryry", "K_rzrz")
    K_units = ("N/mm",) * 3 + ("N mm/rad",) * 3
    rows = [
        ("theta_deg", sz.theta_deg, "deg", "config (Sec. 4.1)"),
        ("theta_balanced_deg", sz.theta_balanced_deg, "deg", "Eq. 44 with Eq. 43: r_k2 = 1"),
        ("theta_balanced_K_deg", theta_K, "deg", "Eq. 44 on K = J^T k J (legs at angle theta)"),
        ("k_d", sz.k_d, "N/mm", "Eq. 45"),
        ("k_z", sz.k_z, "N/mm", "Eq. 41 with k_n = k_d"),
        ("k_x", sz.k_x, "N/mm", "Eq. 42 with k_n = k_d"),
        ("k_y", sz.k_y, "N/mm", "Eq. 42 with k_n = k_d"),
        ("r_k1", sz.r_k1, "1", "Eq. 43"),
        ("r_k2", sz.r_k2, "1", "Eq. 43"),
        ("isolator_stiffness", sz.isolator_stiffness, "N/mm", "k_z (vertical, the rated-load direction)"),
        ("rated_load", sz.rated_load, "N", "config (Sec. 4.1)"),
        ("deformation", sz.deformation, "mm", "rated_load / isolator_stiffness"),
        ("l0_printed_formula", sz.l0_printed_formula, "mm", "h / cos(theta) - 2 s as printed"),
        ("l0_sin_reading", g.h / math.sin(math.radians(g.theta_deg)) - 2 * g.s, "mm", "h / sin(theta) - 2 s"),
        ("l0_joints", sz.l0_joints, "mm", "mean nominal leg length from the joints (Eq. 46)"),
        ("l_min", sz.l_min, "mm", "Eq. 46 at P = (0, 0, h - deformation)"),
        ("l_max", sz.l_max, "mm", "Eq. 46 at P = (0, 0, h + deformation)"),
        ("l_min_printed_reading", sz.l_min_printed_reading, "mm", "l0_joints - deformation / sin(theta)"),
        ("l_max_printed_reading", sz.l_max_printed_reading, "mm", "l0_joints + deformation / sin(theta)"),
        *[
            (n, v, u, "K = J^T diag(k_d) J at nominal pose")
            for n, v, u in zip(K_names, sz.K_diag, K_units, strict=True)
        ],
        ("K_ratio_x_z", sz.K_ratio_x_z, "1", "K_xx / K_zz"),
    ]
    sizing = pd.DataFrame(rows, columns=["quantity", "value", "unit", "source"])
    sw = stiffness_cfg["theta_sweep_deg"]
    curve = ratio_curve(g, sw["start"], sw["stop"], sw["num"])

    art = "results/stiffness/sizing.csv"
    verdicts: list[Verdict] = []
    # S1: theta at r_k2 = 1 (printed as an integer, 34 deg).
    pv = paper_value(registry, "S1")["theta_deg"]
    cmp = compare_printed(sz.theta_balanced_deg, pv)
    verdicts.append(
        decide(
            "S1",
            {"theta_deg": sz.theta_balanced_deg},
            cmp,
            f"Eq. 43 gives r_k2 = (2/3) cot(theta) >= r_k1 for all theta, so Eq. 44 means r_k2 = 1, "
            f"theta* = atan(2/3) = {sz.theta_balanced_deg:.3f} deg (exact, sympy); the stiffness matrix "
            f"K = J^T k J of legs at angle theta balances instead at {theta_K:.2f} deg "
            f"(K_xx/K_zz = cot^2(theta)/2 for radial legs); {art}.",
        )
    )
    # S2: isolator stiffness.
    pv = paper_value(registry, "S2")["stiffness_N_per_mm"]
    cmp = compare_printed(sz.isolator_stiffness, pv)
    alt_ky = float(4 * k_m * math.cos(math.radians(g.theta_deg)))
    alt_kz = float(6 * k_m * math.sin(math.radians(g.theta_deg)))
    # the reading "k_m in place of k_d" (Eqs. 41-42 with k_n = k_m), carried through S2, S3 and S4
    km_kz = float(vertical_stiffness(k_m, g.theta_deg))
    km_delta = static_deformation(load, km_kz)
    km_lo, km_hi = leg_range_geometric(g, km_delta)
    km_note = f"k_n = k_m = {k_m:g} N/mm in Eq. 41: k_z = {km_kz:.2f} N/mm, deformation {km_delta:.3f} mm"
    verdicts.append(
        decide(
            "S2",
            {"stiffness_N_per_mm": sz.isolator_stiffness, "k_d": sz.k_d, "k_x": sz.k_x, "k_y": sz.k_y},
            cmp,
            f"Eq. 45 gives k_d = {sz.k_d:.2f} N/mm and Eqs. 41-42 k_z = {sz.k_z:.1f}, k_x = {sz.k_x:.1f}, "
            f"k_y = {sz.k_y:.1f} N/mm; the printed {pv:g} is reproduced only by using k_m in place of k_d "
            f"(4 k_m cos(theta) = {alt_ky:.1f}, 6 k_m sin(theta) = {alt_kz:.1f}); {art}.",
            {"km_for_kd": under_printed({"stiffness_N_per_mm": km_kz}, km_kz, pv, km_note)},
        )
    )
    # S3: static deformation under the rated load.
    pv = paper_value(registry, "S3")["deformation_mm"]
    k_printed = paper_value(registry, "S2")["stiffness_N_per_mm"]
    cmp = compare_printed(sz.deformation, pv)
    verdicts.append(
        decide(
            "S3",
            {"deformation_mm": sz.deformation},
            cmp,
            f"{load:g} N / k_z = {sz.deformation:.2f} mm with k_z of Eqs. 41, 45; the printed {pv:g} mm follows "
            f"from the printed {k_printed:g} N/mm only approximately ({load / k_printed:.2f} mm) and from "
            f"4 k_m cos(theta) = {alt_ky:.1f} N/mm as {load / alt_ky:.2f} mm; {art}.",
            {"km_for_kd": under_printed({"deformation_mm": km_delta}, km_delta, pv, km_note)},
        )
    )
    # S4: leg-length range.
    pv = paper_value(registry, "S4")
    ours = {"l_min_mm": sz.l_min, "l_max_mm": sz.l_max}
    cmp = compare_printed([sz.l_min, sz.l_max], [pv["l_min_mm"], pv["l_max_mm"]])
    half = 0.5 * (pv["l_max_mm"] - pv["l_min_mm"])
    centre = 0.5 * (pv["l_max_mm"] + pv["l_min_mm"])
    d_printed = paper_value(registry, "S3")["deformation_mm"]
    l0_printed = paper_value(registry, "S5")["l0_mm"]
    stroke = d_printed / math.sin(math.radians(g.theta_deg))
    verdicts.append(
        decide(
            "S4",
            ours,
            cmp,
            f"IK (Eq. 46) with the platform moved vertically by +-{sz.deformation:.2f} mm (the S3 deformation) "
            f"gives {sz.l_min:.1f}-{sz.l_max:.1f} mm; the printed range is {centre:g} +- {half:.2f} mm and "
            f"{half:.2f} ~ {d_printed:g} / sin(theta) = {d_printed / math.sin(math.radians(g.theta_deg)):.2f}, which divides "
            f"by sin(theta) where the leg geometry multiplies (a leg changes by about delta sin(theta)); {art}.",
            {"km_for_kd": under_printed(
                {"l_min_mm": km_lo, "l_max_mm": km_hi}, [km_lo, km_hi], [pv["l_min_mm"], pv["l_max_mm"]],
                f"Eq. 46 at P = (0, 0, h -+ {km_delta:.3f}) mm ({km_note})",
            ),
             "stroke_over_sin": under_printed(
                {"l_min_mm": l0_printed - stroke, "l_max_mm": l0_printed + stroke},
                [l0_printed - stroke, l0_printed + stroke], [pv["l_min_mm"], pv["l_max_mm"]],
                f"l0 -+ delta / sin(theta) with the printed l0 = {l0_printed:g} mm (S5) and delta = {d_printed:g} mm "
                f"(S3): stroke {stroke:.3f} mm",
            )},
        )  # fmt: skip
    )
    # S5: initial outrigger length.
    pv = paper_value(registry, "S5")["l0_mm"]
    cmp = compare_printed(sz.l0_printed_formula, pv)
    l0_sin = g.h / math.sin(math.radians(g.theta_deg)) - 2 * g.s
    verdicts.append(
        decide(
            "S5",
            {"l0_mm": sz.l0_printed_formula, "l0_joints_mm": sz.l0_joints},
            cmp,
            f"The printed relation h/cos(theta) - 2s gives {sz.l0_printed_formula:.2f} mm, not 160; "
            f"h/sin(theta) - 2s = {l0_sin:.2f} mm and the nominal legs of the joint table "
            f"(P = (0, 0, h), Eq. 46) are {sz.l0_joints:.2f} mm, both about 160; {art}.",
            {"sin_for_cos_l0": under_printed(
                {"l0_mm": l0_sin}, l0_sin, pv, f"h / sin(theta) - 2 s at theta = {g.theta_deg:g} deg"
            )},
        )  # fmt: skip
    )
    # G1: joint table against the Sec. 2.2 formulas.
    pv = paper_value(registry, "G1")
    a_f, b_f = joints_from_formula(g.h, g.u, g.d, g.s, g.theta_deg)
    # the reading "radii rounded to 0.1 mm before the projection": same formulas, rounded radii
    cos_t = math.cos(math.radians(g.theta_deg))
    r_a, r_b = round(g.u + g.s * cos_t, 1), round(g.d - g.s * cos_t, 1)
    a_r, b_r = joints_from_formula(g.h, r_a - g.s * cos_t, r_b + g.s * cos_t, g.s, g.theta_deg)
    cmp = compare_printed(np.vstack([a_f, b_f]), pv["a"] + pv["b"])
    worst = np.vstack([a_f, b_f]).ravel()[cmp.worst]
    printed = np.ravel(np.asarray(pv["a"] + pv["b"], dtype=float))[cmp.worst]
    verdicts.append(
        decide(
            "G1",
            {"a": a_f, "b": b_f},
            cmp,
            f"Sec. 2.2 formulas evaluated at h, u, d, s, theta = {g.h:g}, {g.u:g}, {g.d:g}, {g.s:g}, "
            f"{g.theta_deg:g} deg differ from the printed table by at most {cmp.max_abs_error:.3f} mm; the binding "
            f"entry is {worst:.3f} printed as {printed:g} (rounding the radius first, "
            f"(u + s cos(theta)) = {g.u + g.s * math.cos(math.radians(g.theta_deg)):.2f} -> 84.5, reproduces it); "
            f"results/stiffness/sizing.csv and config/claims.yaml.",
            {"radius_rounded": under_printed(
                {"a": a_r, "b": b_r}, np.vstack([a_r, b_r]), pv["a"] + pv["b"],
                f"Sec. 2.2 with the radii rounded to 0.1 mm first: u + s cos(theta) = {r_a:.1f}, "
                f"d - s cos(theta) = {r_b:.1f} mm",
            )},
        )  # fmt: skip
    )
    return sizing, curve, verdicts
