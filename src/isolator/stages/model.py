"""The model stage: the quadratic system of Sec. 3.3 (Eqs. 25-32) against the blocks printed in Sec. 4.3.

:func:`run` parses the stage's geometry once and returns the entry-by-entry comparison of the
Sec. 4.3 blocks with the derived Hessians, the per-block match summary, the numeric ``(Q, C)`` at
the test pose, the exact structure comparison of Eqs. 28-30 and the verdicts (M1, K5-K8).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import pandas as pd
from numpy.typing import ArrayLike

from ..geometry import Geometry, load_geometry
from ..kinematics import leg_lengths
from ..ledger import Verdict, half_unit_last_digit, under_reading
from ..model.exact import X_ORDER
from ..model.printed import READINGS, derived_blocks, printed_numeric_entries, structure_comparison
from ..model.quadratic import leg_hessians, quadratic_system, residual
from ..quaternion import dual_quaternion_from_pose, rotation_from_euler
from .ik import check_pose_config

__all__ = [
    "q_comparison_rows",
    "block_match_summary",
    "constant_vector",
    "model_verdicts",
    "structure_text",
    "run",
]


def q_comparison_rows(
    geometry: Geometry, registry: Mapping[str, Any], readings: Sequence[str] | None = None
) -> list[dict[str, Any]]:
    """Entry-by-entry comparison of the Sec. 4.3 blocks with the derived numeric Hessians.

    Parameters
    ----------
    geometry : Geometry
        Joints (``paper_table`` is the paper's input; ``paper_formula`` for comparison).
    registry : mapping
        The claims registry (paper values of K6-K8).
    readings : sequence of str, optional
        Keys of :data:`READINGS`; default all.

    Returns
    -------
    list of dict
        Columns ``geometry, reading, claim, block, row, col, paper_value, derived_value,
        abs_error, tolerance, match, placement``. ``Q`` does not depend on the leg lengths. An
        entry without a position has ``derived_value``/``abs_error`` empty and ``match`` False.

    References
    ----------
    Zheng et al. (2023), Eqs. 28-30 and Sec. 4.3.
    """
    g = geometry
    H = leg_hessians(g.a, g.b)
    readings = list(READINGS) if readings is None else list(readings)
    entries = printed_numeric_entries(registry)
    out = []
    for reading in readings:
        blocks = [derived_blocks(H[j], reading) for j in range(6)]
        for e in entries:
            row = {"geometry": g.name, "reading": reading, **e}
            if e["row"] is None:
                row.update(derived_value=None, abs_error=None, match=False)
            else:
                d = float(blocks[e["joint"] - 1][e["part"]][e["row"] - 1, e["col"] - 1]) + 0.0
                err = abs(d - e["paper_value"])
                row.update(derived_value=d, abs_error=err, match=bool(err <= e["tolerance"]))
            out.append(row)
    return out


def block_match_summary(geometry: Geometry, registry: Mapping[str, Any]) -> list[dict[str, Any]]:
    """For each printed Sec. 4.3 block, reading and joint index, how many placed entries agree.

    Tests whether a joint-index permutation or another reading (:data:`READINGS`) explains the
    printed numbers: a row with ``matched == placed`` means the derived block of that joint
    reproduces every placed printed entry within half a printed unit.

    Parameters
    ----------
    geometry : Geometry
        Joints, mm.
    registry : mapping
        Claims registry (K6-K8 paper values).

    Returns
    -------
    list of dict
        ``geometry, block, reading, joint, placed, matched, max_abs_error``.

    References
    ----------
    Zheng et al. (2023), Sec. 4.3.
    """
    g = geometry
    H = leg_hessians(g.a, g.b)
    entries = [e for e in printed_numeric_entries(registry) if e["row"] is not None]
    out = []
    for blk in dict.fromkeys(e["block"] for e in entries):
        sel = [e for e in entries if e["block"] == blk]
        for reading in READINGS:
            for j in range(6):
                d = derived_blocks(H[j], reading)[sel[0]["part"]]
                errs = [abs(float(d[e["row"] - 1, e["col"] - 1]) - e["paper_value"]) for e in sel]
                ok = [err <= e["tolerance"] for err, e in zip(errs, sel, strict=True)]
                out.append(
                    {
                        "geometry": g.name,
                        "block": blk,
                        "reading": reading,
                        "joint": j + 1,
                        "placed": len(sel),
                        "matched": int(sum(ok)),
                        "max_abs_error": max(errs),
                    }
                )
    return out


def constant_vector(geometry: Geometry, P: ArrayLike, euler_deg: ArrayLike) -> dict[str, Any]:
    """``C`` of Eq. 27 at a pose, with the leg lengths from inverse kinematics (Eq. 46).

    Parameters
    ----------
    geometry : Geometry
        Joints, mm.
    P : array_like, shape (3,)
        Platform position, mm.
    euler_deg : array_like, shape (3,)
        ``(alpha, beta, gamma)`` of Eq. 17, degrees.

    Returns
    -------
    dict
        ``lengths`` (6,), ``C`` (8,), ``x`` (8,) the dual quaternion of the pose
        (``q_d = P q_r / 2``, vector parts first) and ``f_at_x`` (8,) the residual there.

    Notes
    -----
    .. math:: C_i = \\|a_i\\|^2 + \\|b_i\\|^2 - \\|l_i\\|^2

    References
    ----------
    Zheng et al. (2023), Eqs. 17, 27, 46.
    """
    g = geometry
    R = rotation_from_euler(np.asarray(euler_deg, dtype=float), degrees=True)
    P = np.asarray(P, dtype=float)
    lengths = leg_lengths(g, P, R)
    Q, C = quadratic_system(g, lengths)
    x = dual_quaternion_from_pose(P, R)
    return {"lengths": lengths, "C": C, "x": x, "f_at_x": residual(Q, C, x)}


def _block_verdict(rows: list[dict[str, Any]], claim: str) -> tuple[str, float, float, str]:
    sel = [r for r in rows if r["claim"] == claim]
    placed = [r for r in sel if r["row"] is not None]
    err = max(r["abs_error"] for r in placed)
    tol = max(r["tolerance"] for r in placed)
    bad = [f"{r['block']}({r['row']},{r['col']})" for r in placed if not r["match"]]
    return ("reproduced" if not bad and len(placed) == len(sel) else "not_reproduced"), err, tol, ", ".join(bad)


def model_verdicts(
    registry: Mapping[str, Any],
    P: ArrayLike,
    euler_deg: ArrayLike,
    geometry: Geometry,
    artefact: str = "results/model/q_comparison.csv",
    claim_ids: Sequence[str] = ("M1", "K5", "K6", "K7", "K8"),
) -> list[Verdict]:
    """Verdicts for claims M1, K5, K6, K7, K8 (or the subset ``claim_ids``).

    Parameters
    ----------
    registry : mapping
        Claims registry (paper values).
    P, euler_deg : array_like, shape (3,)
        The Sec. 4.3 test pose (mm; Eq. 17 angles in degrees).
    geometry : Geometry
        The paper's joints (``paper_table``).
    artefact : str
        Path of the comparison table named in the evidence.
    claim_ids : sequence of str
        Which verdicts to return (a claim may be decided by another stage, e.g. K5 by ``ik``).

    Returns
    -------
    list of Verdict

    References
    ----------
    Zheng et al. (2023), Eqs. 27-31, Sec. 4.3.
    """
    g = geometry
    claims = {c["id"]: c for c in registry["claims"]}
    verdicts: list[Verdict] = []

    # M1: the structure of Eqs. 28-30 for the stated x.
    s = structure_comparison()["summary"]
    stated_ok = not s["mismatches_stated_x"]
    swapped_bad = s["mismatches_swapped_x"]
    m1 = {
        "q_d_q_d_block_8I": bool(s["qd_qd_block_is_8I"]),
        "q_r_q_r_block_8I": bool(s["qr_qr_block_is_8I"]),
        "derived_Q12_antisymmetric": bool(s["derived_Q12_antisymmetric"]),
        "derived_Q22_symmetric": bool(s["derived_Q22_symmetric"]),
        "printed_Q22_symmetric": bool(s["printed_Q22_symmetric"]),
        "entries_mismatching_for_stated_x": len(s["mismatches_stated_x"]),
        "entries_mismatching_for_x_qd_qr": [f"Q_i{b}({r},{c})" for b, r, c in swapped_bad],
        "derived_Q22_23": s["derived_Q22_23"],
        "printed_Q22_23": s["printed_Q22_23"],
    }
    verdicts.append(
        Verdict(
            "M1",
            m1,
            "reproduced" if stated_ok else "not_reproduced",
            "Exact sympy Hessian of |2q_d + q_r a - b q_r|^2 - l^2 (|q_r a|^2 -> |a|^2, |b q_r|^2 -> |b|^2) "
            "for symbolic a_i, b_i: for the stated x = (q_r, q_d) the 8E block is the q_d-q_d (second) "
            f"block, so {len(s['mismatches_stated_x'])} entries of Eqs. 28-30 fail; with x = (q_d, q_r) "
            "Eq. 29 holds exactly and Eq. 30 fails only at entries (2,3),(3,2) (derived "
            f"{s['derived_Q22_23']}, printed {s['printed_Q22_23']}; 'a b_ixiy' read as a_ix b_iy); "
            f"see {artefact.replace('q_comparison.csv', 'structure.txt')}.",
            under={"x_qd_qr": under_reading(
                {"entries_mismatching": m1["entries_mismatching_for_x_qd_qr"]}, None, None,
                f"Eqs. 28-30 against the exact Hessian for x = (q_d, q_r): {len(swapped_bad)} entries differ",
                "reproduced" if not swapped_bad else "not_reproduced",
            )},
        )  # fmt: skip
    )

    # K5: C at the test pose with IK lengths.
    res = constant_vector(g, P, euler_deg)
    paper_c = claims["K5"]["paper_value"]["C"]
    tols = np.array([half_unit_last_digit(v) for v in paper_c])
    errs = np.abs(res["C"] - np.asarray(paper_c, dtype=float))
    ok = bool(np.all(errs <= tols))
    verdicts.append(
        Verdict(
            "K5",
            {"C": res["C"], "lengths": res["lengths"], "per_entry_abs_error": errs},
            "reproduced" if ok else "not_reproduced",
            f"C_i = |a_i|^2 + |b_i|^2 - l_i^2 with IK lengths (Eq. 46) at P=(5,15,100), Euler (8,-5,10) deg "
            f"(Eq. 17), {g.name} joints; largest error/tolerance ratio {float(np.max(errs / tols)):.3g}; "
            f"see {artefact.replace('q_comparison.csv', 'Q.npz')}.",
            abs_error=float(errs.max()),
            tolerance=float(tols.max()),
        )
    )

    # K6-K8: printed numeric blocks, under the paper's own reading = stated x order.
    H = leg_hessians(g.a, g.b)
    rows_stated = q_comparison_rows(g, registry, ["stated_x"])
    rows_swapped = q_comparison_rows(g, registry, ["swapped_x"])
    for cid in ("K6", "K7", "K8"):
        v_st, e_st, tol, bad_st = _block_verdict(rows_stated, cid)
        v_sw, e_sw, _, bad_sw = _block_verdict(rows_swapped, cid)
        blocks = sorted({r["block"] for r in rows_swapped if r["claim"] == cid})
        value = {
            reading: {blk: (derived_blocks(H[int(blk[2]) - 1], reading)[blk[3:]] + 0.0).tolist() for blk in blocks}
            for reading in ("stated_x", "swapped_x")
        }
        extra = ""
        if bad_sw:
            extra = (
                " The +-54.8 entries are 4(a_y b_x - a_x b_y) = +-54.72 exactly; +-54.8 is 4 x (+-13.7), the "
                "bracket +-13.68 rounded to 0.1 before multiplying."
            )
        if cid == "K7":
            extra += (
                " Q_522 is malformed as printed (13 numbers for 16 places; row 2's third number -3020 "
                "cannot be placed; entries (1,4),(2,3),(2,4),(3,4) are missing)."
            )
        n_placed = sum(1 for r in rows_stated if r["claim"] == cid and r["row"] is not None)
        n_bad_st = len(bad_st.split(", ")) if bad_st else 0
        if v_st == "reproduced":
            verdict, err = "reproduced", e_st
            msg = f"all {n_placed} placed entries agree for the stated x = (q_r, q_d)."
        else:
            verdict, err = "not_reproduced", e_st
            alt = "all agree" if not bad_sw else f"all but {bad_sw} agree (max error {e_sw:.3g})"
            msg = (
                f"for the stated x = (q_r, q_d) {n_bad_st} of {n_placed} placed entries disagree; with x read "
                f"as (q_d, q_r), Eq. 28's block order, {alt}."
            )
        under = {}
        for key, rows in (("x_qd_qr", rows_swapped),):
            v_u, _, _, bad_u = _block_verdict(rows, cid)
            sel = [r for r in rows if r["claim"] == cid]
            # the binding entry: largest error / tolerance among the placed ones (each at its printed precision)
            bind = max((r for r in sel if r["row"] is not None), key=lambda r: r["abs_error"] / r["tolerance"])
            unplaced = sum(1 for r in sel if r["row"] is None)
            under[key] = under_reading(
                {"entries_disagreeing": bad_u.split(", ") if bad_u else [], "entries_unplaceable": unplaced},
                bind["abs_error"], bind["tolerance"],
                f"{sum(1 for r in sel if r['row'] is not None and not r['match'])} of {len(sel) - unplaced} placed "
                f"entries disagree (binding {bind['block']}({bind['row']},{bind['col']}): error "
                f"{bind['abs_error']:.3g}, tolerance {bind['tolerance']:g}), {unplaced} printed numbers cannot be placed",
                v_u,
            )
        verdicts.append(
            Verdict(
                cid,
                value,
                verdict,
                f"Numeric Hessian blocks for {g.name} joints compared entry by entry with Sec. 4.3 "
                f"(tolerance half a printed unit): {msg}{extra} See {artefact}.",
                abs_error=float(err),
                tolerance=float(tol),
                under=under,
            )
        )  # fmt: skip
    unknown = set(claim_ids) - {v.id for v in verdicts}
    if unknown:
        raise ValueError(f"claim_ids must be among M1, K5, K6, K7, K8; got {sorted(unknown)}")
    return [v for v in verdicts if v.id in claim_ids]


def structure_text(sc: Mapping[str, Any]) -> str:
    """The text of ``results/model/structure.txt`` from :func:`isolator.model.printed.structure_comparison`.

    Parameters
    ----------
    sc : mapping
        ``{"summary": ..., "entries": ...}`` as returned by ``structure_comparison()``.

    Returns
    -------
    str
        Summary lines, the two readings, then one tab-separated line per entry (ends with a newline).

    References
    ----------
    Zheng et al. (2023), Eqs. 28-30.
    """
    lines = ["# Eqs. 28-30 as printed vs the exact Hessian (symbolic a_i, b_i); x = (q_r, q_d) derived order"]
    lines += [f"{k}: {v}" for k, v in sc["summary"].items()]
    lines += ["", "# readings"] + [f"{k}: {v}" for k, v in READINGS.items() if k in ("stated_x", "swapped_x")]
    lines += ["", "reading\tblock\trow\tcol\tmatch\tprinted\tderived\tdifference"]
    lines += [
        f"{e['reading']}\t{e['block']}\t{e['row']}\t{e['col']}\t{e['match']}\t{e['printed']}\t{e['derived']}\t"
        f"{e['difference']}"
        for e in sc["entries"]
    ]
    return "\n".join(lines) + "\n"


def run(
    geometry: Geometry | str | Mapping[str, Any],
    registry: Mapping[str, Any],
    test_pose: Mapping[str, Any],
    claim_ids: Sequence[str] = ("M1", "K6", "K7", "K8"),
    artefact: str = "results/model/q_comparison.csv",
) -> dict[str, Any]:
    """Run the model stage.

    Parameters
    ----------
    geometry : Geometry, str or mapping
        The stage's geometry (config section); parsed once by :func:`isolator.geometry.load_geometry`.
        The ``paper_formula`` joints are compared alongside.
    registry : mapping
        The claims registry (paper values of K5-K8).
    test_pose : mapping
        ``{"P": (3,), "euler_deg": (3,)}``, the Sec. 4.3 test pose (mm, Eq. 17 degrees).
    claim_ids : sequence of str
        Verdicts to return.
    artefact : str
        Path of the comparison table named in the evidence.

    Returns
    -------
    dict
        ``q_comparison`` and ``block_summary`` (DataFrames), ``npz`` (arrays ``Q, C, x_order,
        lengths, x_test_pose, f_at_test_pose``), ``structure`` (text), ``verdicts`` (list of
        Verdict), ``max_abs_f`` (float, ``max |f(x_true)|`` at the test pose).

    References
    ----------
    Zheng et al. (2023), Eqs. 17, 27-32, 46 and Sec. 4.3.
    """
    g = load_geometry(geometry)
    check_pose_config(test_pose, "test_pose")
    variants = (g, load_geometry("paper_formula"))
    rows: list[dict[str, Any]] = []
    for variant in variants:
        rows += q_comparison_rows(variant, registry)
    summary: list[dict[str, Any]] = []
    for variant in variants:
        summary += block_match_summary(variant, registry)
    res = constant_vector(g, test_pose["P"], test_pose["euler_deg"])
    Q, C = quadratic_system(g, res["lengths"])
    npz = {
        "Q": Q,
        "C": C,
        "x_order": np.array(X_ORDER),
        "lengths": res["lengths"],
        "x_test_pose": res["x"],
        "f_at_test_pose": res["f_at_x"],
    }
    verdicts = model_verdicts(
        registry, test_pose["P"], test_pose["euler_deg"], g, artefact=artefact, claim_ids=claim_ids
    )
    return {
        "q_comparison": pd.DataFrame(rows),
        "block_summary": pd.DataFrame(summary),
        "npz": npz,
        "structure": structure_text(structure_comparison()),
        "verdicts": verdicts,
        "max_abs_f": float(np.max(np.abs(res["f_at_x"]))),
    }
