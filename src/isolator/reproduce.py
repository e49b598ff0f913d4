"""Stage computations of the first two stages: stiffness sizing and IK verification.

Each ``*_stage`` function takes plain config mappings and the claims registry, computes every
quantity from the model, and returns its tables and the :class:`~isolator.ledger.Verdict` list.
The Snakemake scripts only read inputs, call these, and write outputs.

Conventions: dual quaternions ``x = (q_r1, q_r2, q_r3, q_r0, q_d1, q_d2, q_d3, q_d0)``, vector parts
first; Euler angles of Eq. 17 in degrees in the config; mm, N, N/mm.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np
import pandas as pd
from scipy.optimize import brentq

from .geometry import PAPER_DIMENSIONS, joints_from_formula, load_geometry
from .kinematics import leg_lengths
from .ledger import PrintedComparison, Verdict, compare_printed, max_abs_error, paper_value
from .model import quadratic_system
from .quaternion import (
    dual_part_eq48,
    dual_quaternion_from_pose,
    euler_from_rotation,
    pose_from_dual_quaternion,
    quaternion_from_rotation,
    rotation_from_euler,
    unit_dual_quaternion_residual,
)
from .stiffness import cartesian_stiffness, size_isolator, stiffness_ratios

__all__ = [
    "stiffness_stage",
    "ratio_curve",
    "stiffness_matrix_ratios",
    "balanced_angle_stiffness_matrix",
    "ik_stage",
    "pose_record",
]


def _decide(claim_id: str, value: Any, cmp: PrintedComparison, evidence: str) -> Verdict:
    """Verdict of a numeric claim from its element-wise comparison with the printed values."""
    verdict = "reproduced" if cmp.passed else "not_reproduced"
    return Verdict(claim_id, value, verdict, evidence, cmp.worst_error, cmp.worst_tolerance)


def _layout_at_angle(geometry_cfg: Mapping[str, Any], theta_deg: float):
    """Sec. 2.2 layout whose legs make the angle ``theta`` with the horizontal at the nominal pose.

    ``u, d, s`` come from the config; the height is adapted,
    ``h = (d - u - 2 s cos(theta)) tan(theta) + 2 s sin(theta)``, because with a fixed envelope the
    leg angle is ``atan((h - 2 s sin(theta)) / (d - u - 2 s cos(theta)))`` whatever ``theta`` the
    formulas are given. At the paper's inputs this gives h = 99.8 mm for theta = 34 deg.
    """
    dims = {k: float(geometry_cfg.get(k, v)) for k, v in PAPER_DIMENSIONS.items() if k not in ("theta_deg", "h")}
    t = math.radians(theta_deg)
    h = (dims["d"] - dims["u"] - 2 * dims["s"] * math.cos(t)) * math.tan(t) + 2 * dims["s"] * math.sin(t)
    a, b = joints_from_formula(h=h, theta_deg=theta_deg, **dims)
    return load_geometry({"variant": "custom", "joints": {"a": a, "b": b}, "theta_deg": theta_deg, "h": h, **dims})


def stiffness_matrix_ratios(geometry_cfg: Mapping[str, Any], theta_deg: float) -> tuple[float, float]:
    """``(K_xx / K_zz, K_yy / K_zz)`` of ``K = J^T k J`` for the layout of :func:`_layout_at_angle`."""
    g = _layout_at_angle(geometry_cfg, theta_deg)
    K = cartesian_stiffness(g, 1.0, g.nominal_position, np.eye(3))
    return float(K[0, 0] / K[2, 2]), float(K[1, 1] / K[2, 2])


def balanced_angle_stiffness_matrix(geometry_cfg: Mapping[str, Any]) -> float:
    """Leg angle (deg) where ``max(K_xx, K_yy) = K_zz``: Eq. 44 decided on the stiffness matrix."""
    return float(brentq(lambda t: max(stiffness_matrix_ratios(geometry_cfg, t)) - 1.0, 5.0, 85.0, xtol=1e-10))


def ratio_curve(geometry_cfg: Mapping[str, Any], start: float, stop: float, num: int) -> pd.DataFrame:
    """Fig. 6 data: Eq. 43 ratios and, as an independent route, those of ``K = J^T k J``.

    For each angle the layout of :func:`_layout_at_angle` is built and its stiffness matrix taken
    at the nominal pose ``P = (0, 0, h)``, ``R = I``.
    """
    th = np.linspace(start, stop, int(num))
    r1, r2 = stiffness_ratios(th)
    kx, ky = zip(*(stiffness_matrix_ratios(geometry_cfg, float(t)) for t in th), strict=True)
    return pd.DataFrame({"theta_deg": th, "r_k1": r1, "r_k2": r2, "K_ratio_x_z": kx, "K_ratio_y_z": ky})


def stiffness_stage(
    geometry_cfg: Mapping[str, Any], stiffness_cfg: Mapping[str, Any], registry: Mapping[str, Any]
) -> tuple[pd.DataFrame, pd.DataFrame, list[Verdict]]:
    """Sec. 4.1 sizing (Eqs. 41-45), the Fig. 6 curve, and verdicts S1-S5 and G1.

    Returns
    -------
    sizing : DataFrame
        Columns ``quantity, value, unit, source``.
    curve : DataFrame
        See :func:`ratio_curve`.
    verdicts : list of Verdict
    """
    g = load_geometry(geometry_cfg)
    k_s, k_m, load = (float(stiffness_cfg[k]) for k in ("k_s", "k_m", "rated_load"))
    sz = size_isolator(g, k_s, k_m, load)
    theta_K = balanced_angle_stiffness_matrix(geometry_cfg)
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
        *[(n, v, u, "K = J^T diag(k_d) J at nominal pose") for n, v, u in zip(K_names, sz.K_diag, K_units, strict=True)],
        ("K_ratio_x_z", sz.K_ratio_x_z, "1", "K_xx / K_zz"),
    ]
    sizing = pd.DataFrame(rows, columns=["quantity", "value", "unit", "source"])
    sw = stiffness_cfg["theta_sweep_deg"]
    curve = ratio_curve(geometry_cfg, sw["start"], sw["stop"], sw["num"])

    art = "results/stiffness/sizing.csv"
    verdicts: list[Verdict] = []
    # S1: theta at r_k2 = 1 (printed as an integer, 34 deg).
    pv = paper_value(registry, "S1")["theta_deg"]
    cmp = compare_printed(sz.theta_balanced_deg, pv)
    verdicts.append(
        _decide(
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
    verdicts.append(
        _decide(
            "S2",
            {"stiffness_N_per_mm": sz.isolator_stiffness, "k_d": sz.k_d, "k_x": sz.k_x, "k_y": sz.k_y},
            cmp,
            f"Eq. 45 gives k_d = {sz.k_d:.2f} N/mm and Eqs. 41-42 k_z = {sz.k_z:.1f}, k_x = {sz.k_x:.1f}, "
            f"k_y = {sz.k_y:.1f} N/mm; the printed {pv:g} is reproduced only by using k_m in place of k_d "
            f"(4 k_m cos(theta) = {alt_ky:.1f}, 6 k_m sin(theta) = {alt_kz:.1f}); {art}.",
        )
    )
    # S3: static deformation under the rated load.
    pv = paper_value(registry, "S3")["deformation_mm"]
    k_printed = paper_value(registry, "S2")["stiffness_N_per_mm"]
    cmp = compare_printed(sz.deformation, pv)
    verdicts.append(
        _decide(
            "S3",
            {"deformation_mm": sz.deformation},
            cmp,
            f"{load:g} N / k_z = {sz.deformation:.2f} mm with k_z of Eqs. 41, 45; the printed {pv:g} mm follows "
            f"from the printed {k_printed:g} N/mm only approximately ({load / k_printed:.2f} mm) and from "
            f"4 k_m cos(theta) = {alt_ky:.1f} N/mm as {load / alt_ky:.2f} mm; {art}.",
        )
    )
    # S4: leg-length range.
    pv = paper_value(registry, "S4")
    ours = {"l_min_mm": sz.l_min, "l_max_mm": sz.l_max}
    cmp = compare_printed([sz.l_min, sz.l_max], [pv["l_min_mm"], pv["l_max_mm"]])
    half = 0.5 * (pv["l_max_mm"] - pv["l_min_mm"])
    centre = 0.5 * (pv["l_max_mm"] + pv["l_min_mm"])
    d_printed = paper_value(registry, "S3")["deformation_mm"]
    verdicts.append(
        _decide(
            "S4",
            ours,
            cmp,
            f"IK (Eq. 46) with the platform moved vertically by +-{sz.deformation:.2f} mm (the S3 deformation) "
            f"gives {sz.l_min:.1f}-{sz.l_max:.1f} mm; the printed range is {centre:g} +- {half:.2f} mm and "
            f"{half:.2f} ~ {d_printed:g} / sin(theta) = {d_printed / math.sin(math.radians(g.theta_deg)):.2f}, which divides "
            f"by sin(theta) where the leg geometry multiplies (a leg changes by about delta sin(theta)); {art}.",
        )
    )
    # S5: initial outrigger length.
    pv = paper_value(registry, "S5")["l0_mm"]
    cmp = compare_printed(sz.l0_printed_formula, pv)
    l0_sin = g.h / math.sin(math.radians(g.theta_deg)) - 2 * g.s
    verdicts.append(
        _decide(
            "S5",
            {"l0_mm": sz.l0_printed_formula, "l0_joints_mm": sz.l0_joints},
            cmp,
            f"The printed relation h/cos(theta) - 2s gives {sz.l0_printed_formula:.2f} mm, not 160; "
            f"h/sin(theta) - 2s = {l0_sin:.2f} mm and the nominal legs of the joint table "
            f"(P = (0, 0, h), Eq. 46) are {sz.l0_joints:.2f} mm, both about 160; {art}.",
        )
    )
    # G1: joint table against the Sec. 2.2 formulas.
    pv = paper_value(registry, "G1")
    a_f, b_f = joints_from_formula(g.h, g.u, g.d, g.s, g.theta_deg)
    cmp = compare_printed(np.vstack([a_f, b_f]), pv["a"] + pv["b"])
    worst = np.vstack([a_f, b_f]).ravel()[cmp.worst]
    printed = np.ravel(np.asarray(pv["a"] + pv["b"], dtype=float))[cmp.worst]
    verdicts.append(
        _decide(
            "G1",
            {"a": a_f, "b": b_f},
            cmp,
            f"Sec. 2.2 formulas evaluated at h, u, d, s, theta = {g.h:g}, {g.u:g}, {g.d:g}, {g.s:g}, "
            f"{g.theta_deg:g} deg differ from the printed table by at most {cmp.max_abs_error:.3f} mm; the binding "
            f"entry is {worst:.3f} printed as {printed:g} (rounding the radius first, "
            f"(u + s cos(theta)) = {g.u + g.s * math.cos(math.radians(g.theta_deg)):.2f} -> 84.5, reproduces it); "
            f"results/stiffness/sizing.csv and config/claims.yaml.",
        )
    )
    return sizing, curve, verdicts


def pose_record(P: Any, euler_deg: Any) -> dict[str, Any]:
    """R (Eq. 17), q_r, q_d (this project's sign) and q_d by Eq. 48 as printed for a pose."""
    R = rotation_from_euler(euler_deg, degrees=True)
    x = dual_quaternion_from_pose(P, R)
    return {
        "P": list(map(float, P)),
        "euler_deg": list(map(float, euler_deg)),
        "R": R,
        "q_r": x[:4],
        "q_d": x[4:],
        "q_d_eq48": dual_part_eq48(P, x[:4]),
        "x": x,
    }


def ik_stage(
    geometry_cfg: Mapping[str, Any],
    test_pose: Mapping[str, Any],
    initial_guess: Mapping[str, Any],
    registry: Mapping[str, Any],
) -> tuple[dict[str, Any], list[Verdict]]:
    """IK verification at the test pose of Sec. 4.3 and verdicts K1-K5, K9.

    Returns
    -------
    record : dict
        JSON-ready: pose, R, leg lengths, q_r, q_d, C, the initial guess in dual-quaternion form,
        checks of the printed (q_r, q_d).
    verdicts : list of Verdict
    """
    g = load_geometry(geometry_cfg)
    tp = pose_record(test_pose["P"], test_pose["euler_deg"])
    ig = pose_record(initial_guess["P"], initial_guess["euler_deg"])
    lengths = leg_lengths(g, tp["P"], tp["R"])
    _, C = quadratic_system(g, lengths)
    art = "results/ik/test_pose.json"

    # Readings of the printed R: the same Euler formula with the angles taken as radians.
    R_rad = rotation_from_euler(test_pose["euler_deg"], degrees=False)
    pv_R = np.asarray(paper_value(registry, "K1")["R"], dtype=float)
    # Printed (q_r, q_d): what pose do they encode?
    pv_qr = np.asarray(paper_value(registry, "K3")["q_r"], dtype=float)
    pv_qd = np.asarray(paper_value(registry, "K4")["q_d"], dtype=float)
    x_printed = np.concatenate([pv_qr, pv_qd])
    P_printed, R_printed = pose_from_dual_quaternion(x_printed)
    printed_unit = unit_dual_quaternion_residual(x_printed)
    qr_from_printed_R = quaternion_from_rotation(pv_R)

    record: dict[str, Any] = {
        "convention": "x = (q_r1, q_r2, q_r3, q_r0, q_d1, q_d2, q_d3, q_d0); q_d = P q_r / 2; Euler by Eq. 17",
        "geometry": g.name,
        "test_pose": {k: tp[k] for k in ("P", "euler_deg", "R", "q_r", "q_d", "q_d_eq48")},
        "leg_lengths_mm": lengths,
        "C": C,
        "initial_guess": {k: ig[k] for k in ("P", "euler_deg", "R", "q_r", "q_d", "q_d_eq48")},
        "checks": {
            "R_with_angles_in_radians": R_rad,
            "printed_R_minus_radians_reading_max_abs": float(np.abs(pv_R - R_rad).max()),
            "printed_R_orthonormality_error": float(np.abs(pv_R.T @ pv_R - np.eye(3)).max()),
            "q_r_of_printed_R": qr_from_printed_R,
            "printed_x_unit_residual": printed_unit,
            "printed_x_position": P_printed,
            "printed_x_euler_deg": euler_from_rotation(R_printed, degrees=True),
        },
    }

    verdicts: list[Verdict] = []
    # K1: R.
    cmp = compare_printed(tp["R"], paper_value(registry, "K1")["R"])
    err = cmp.max_abs_error
    err_rad = float(np.abs(pv_R - R_rad).max())
    verdicts.append(
        _decide(
            "K1",
            {"R": tp["R"]},
            cmp,
            f"Eq. 17 at {tuple(tp['euler_deg'])} deg gives a near-identity R (max |diff| to the printed {err:.3f}); the "
            f"printed matrix is close to Eq. 17 with the angles read as radians (max |diff| {err_rad:.4f}, "
            f"still beyond the printed digits); {art}.",
        )
    )
    # K2: leg lengths.
    pv = paper_value(registry, "K2")["l_mm"]
    cmp = compare_printed(lengths, pv)
    err = cmp.max_abs_error
    verdicts.append(
        _decide(
            "K2",
            {"l_mm": lengths},
            cmp,
            f"Eq. 46 with R of Eq. 17 in degrees and the {g.name} joints; max |diff| {err:.2e} mm against "
            f"the printed lengths (so the lengths were computed with degrees, unlike the printed R); {art}.",
        )
    )
    # K3: q_r.
    cmp = compare_printed(tp["q_r"], paper_value(registry, "K3")["q_r"])
    err = cmp.max_abs_error
    e_p = record["checks"]["printed_x_euler_deg"]
    verdicts.append(
        _decide(
            "K3",
            {"q_r": tp["q_r"]},
            cmp,
            f"q_r of R (Eq. 17, degrees) by inverting Eq. 20 differs by up to {err:.4f}; the printed q_r "
            f"has norm {math.sqrt(printed_unit[0] + 1):.5f} and encodes Euler angles "
            f"({e_p[0]:.2f}, {e_p[1]:.2f}, {e_p[2]:.2f}) deg, not {tuple(tp['euler_deg'])}; {art}.",
        )
    )
    # K4: q_d.
    cmp = compare_printed(tp["q_d"], paper_value(registry, "K4")["q_d"])
    err = cmp.max_abs_error
    err48 = max_abs_error(tp["q_d_eq48"], pv_qd)
    verdicts.append(
        _decide(
            "K4",
            {"q_d": tp["q_d"], "q_d_eq48": tp["q_d_eq48"]},
            cmp,
            f"q_d = P q_r / 2 (Eq. 21) differs from the printed q_d by up to {err:.3f} (Eq. 48's sign: "
            f"{err48:.3f}); the printed (q_r, q_d) decode to P = ({P_printed[0]:.2f}, {P_printed[1]:.2f}, "
            f"{P_printed[2]:.2f}) mm with q_r.q_d = {printed_unit[1]:.3f} (unit constraint of Eq. 24); {art}.",
        )
    )
    # K5: C.
    pv = paper_value(registry, "K5")["C"]
    cmp = compare_printed(C, pv)
    err = cmp.max_abs_error
    verdicts.append(
        _decide(
            "K5",
            {"C": C},
            cmp,
            f"C_i = |a_i|^2 + |b_i|^2 - l_i^2 (Eq. 27) with the IK lengths, C_7 = -1, C_8 = 0 (Eq. 31); "
            f"max |diff| {err:.3f}; {art}.",
        )
    )
    # K9: initial guess in dual-quaternion form.
    pv = paper_value(registry, "K9")
    err_r = max_abs_error(ig["q_r"], pv["q_r0"])
    err_d = max_abs_error(ig["q_d"], pv["q_d0"])
    cmp = compare_printed(np.concatenate([ig["q_r"], ig["q_d"]]), pv["q_r0"] + pv["q_d0"])
    verdicts.append(
        _decide(
            "K9",
            {"q_r0": ig["q_r"], "q_d0": ig["q_d"]},
            cmp,
            f"P0 = {tuple(ig['P'])} mm, Euler {tuple(ig['euler_deg'])} deg by Eqs. 17, 20, 21 give q_r0, q_d0 differing from "
            f"the printed ones by up to {err_r:.4f} and {err_d:.3f}; the printed q_d0 has 2|q_d0| = "
            f"{2 * np.linalg.norm(pv['q_d0']):.2f} mm where |P0| = {np.linalg.norm(ig['P']):.2f} mm, so it encodes "
            f"another position; {art}.",
        )
    )
    return record, verdicts
