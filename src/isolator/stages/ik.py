"""The IK stage: inverse kinematics at the test pose of Sec. 4.3 (Eqs. 17, 20, 21, 27, 46), verdicts K1-K5, K9.

:func:`run` parses the stage's geometry once; conventions in ``docs/equations.md`` (poses in the
config: mm and Eq. 17 angles in degrees).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import replace
from typing import Any

import numpy as np

from ..checks import check_array, check_keys
from ..geometry import Geometry, load_geometry
from ..kinematics import leg_lengths
from ..ledger import Verdict, compare_printed, max_abs_error, paper_value, under_printed
from ..model.quadratic import quadratic_system
from ..quaternion import (
    dual_part_eq48,
    dual_quaternion_from_pose,
    euler_from_rotation,
    pose_from_dual_quaternion,
    quaternion_from_rotation,
    rotation_from_euler,
    unit_dual_quaternion_residual,
)
from .stiffness import decide

__all__ = ["run", "pose_record", "check_pose_config", "radians_readings"]


def check_pose_config(pose: Mapping[str, Any], name: str) -> Mapping[str, Any]:
    """``pose`` if it is a ``{P: (3,), euler_deg: (3,)}`` mapping of finite numbers, else a one-line ``ValueError``.

    Parameters
    ----------
    pose : mapping
        A pose of the ``poses:`` config section (mm; Eq. 17 angles in degrees).
    name : str
        Its name in the message (e.g. ``"test_pose"``).

    Returns
    -------
    mapping
        ``pose`` itself (the values are not converted).
    """
    if not isinstance(pose, Mapping):
        raise ValueError(f"{name} must be a mapping {{P: [x, y, z], euler_deg: [alpha, beta, gamma]}}")
    check_keys(pose, ("P", "euler_deg"), name)
    for key, unit in (("P", "mm"), ("euler_deg", "degrees")):
        if key not in pose:
            raise ValueError(f"{name}: missing {key} (3 numbers in {unit})")
        check_array(pose[key], f"{name}.{key}", (3,), unit=unit)
    return pose


def pose_record(P: Any, euler_deg: Any) -> dict[str, Any]:
    """R (Eq. 17), q_r, q_d (this project's sign, Eq. 21) and q_d by Eq. 48 as printed for a pose.

    Parameters
    ----------
    P : array_like, shape (3,)
        Position, mm.
    euler_deg : array_like, shape (3,)
        Eq. 17 angles, degrees.

    Returns
    -------
    dict
        ``P, euler_deg`` (lists), ``R, q_r, q_d, q_d_eq48, x`` (arrays).

    References
    ----------
    Zheng et al. (2023), Eqs. 17, 20, 21, 48.
    """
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


def run(
    geometry: Geometry | str | Mapping[str, Any],
    test_pose: Mapping[str, Any],
    initial_guess: Mapping[str, Any],
    registry: Mapping[str, Any],
) -> tuple[dict[str, Any], list[Verdict]]:
    """The IK stage: verification at the test pose of Sec. 4.3 and verdicts K1-K5, K9.

    Parameters
    ----------
    geometry : Geometry, str or mapping
        The ``geometry:`` config section; parsed once by :func:`isolator.geometry.load_geometry`.
    test_pose, initial_guess : mapping
        ``{"P": (3,), "euler_deg": (3,)}`` (mm, Eq. 17 degrees).
    registry : mapping
        The claims registry.

    Returns
    -------
    record : dict
        JSON-ready: pose, R, leg lengths, q_r, q_d, C, the initial guess in dual-quaternion form,
        checks of the printed (q_r, q_d).
    verdicts : list of Verdict

    References
    ----------
    Zheng et al. (2023), Eqs. 17, 20, 21, 24, 27, 31, 46, 48 and Sec. 4.3.
    """
    g = load_geometry(geometry)
    check_pose_config(test_pose, "test_pose")
    check_pose_config(initial_guess, "initial_guess")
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
        decide(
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
        decide(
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
        decide(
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
        decide(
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
        decide(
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
        decide(
            "K9",
            {"q_r0": ig["q_r"], "q_d0": ig["q_d"]},
            cmp,
            f"P0 = {tuple(ig['P'])} mm, Euler {tuple(ig['euler_deg'])} deg by Eqs. 17, 20, 21 give q_r0, q_d0 differing from "
            f"the printed ones by up to {err_r:.4f} and {err_d:.3f}; the printed q_d0 has 2|q_d0| = "
            f"{2 * np.linalg.norm(pv['q_d0']):.2f} mm where |P0| = {np.linalg.norm(ig['P']):.2f} mm, so it encodes "
            f"another position; {art}.",
        )
    )
    rad = radians_readings(g, test_pose, initial_guess, registry)
    verdicts = [replace(v, under={**v.under, "euler_radians": rad[v.id]}) if v.id in rad else v for v in verdicts]
    return record, verdicts


def radians_readings(
    g: Geometry, test_pose: Mapping[str, Any], initial_guess: Mapping[str, Any], registry: Mapping[str, Any]
) -> dict[str, dict[str, Any]]:
    """K1-K5 and K9 re-decided with the Euler angles of Eq. 17 read as radians (one reading for all six).

    Returns claim id -> :func:`isolator.ledger.under_printed` entry (same tolerances as the printed verdicts).

    References
    ----------
    Zheng et al. (2023), Eqs. 17, 20, 21, 27, 46 and Sec. 4.3.
    """
    P = np.asarray(test_pose["P"], dtype=float)
    R = rotation_from_euler(test_pose["euler_deg"], degrees=False)
    x = dual_quaternion_from_pose(P, R)
    lengths = leg_lengths(g, P, R)
    _, C = quadratic_system(g, lengths)
    x0 = dual_quaternion_from_pose(initial_guess["P"], rotation_from_euler(initial_guess["euler_deg"], degrees=False))
    note = "Eq. 17 with the angles {} read as radians"
    out = {
        cid: under_printed({key: ours}, ours, paper_value(registry, cid)[key], note.format(tuple(test_pose["euler_deg"])))
        for cid, key, ours in (("K1", "R", R), ("K2", "l_mm", lengths), ("K3", "q_r", x[:4]), ("K4", "q_d", x[4:]),
                               ("K5", "C", C))
    }  # fmt: skip
    pv = paper_value(registry, "K9")
    out["K9"] = under_printed(
        {"q_r0": x0[:4], "q_d0": x0[4:]}, x0, pv["q_r0"] + pv["q_d0"], note.format(tuple(initial_guess["euler_deg"]))
    )
    return out
