r"""Eqs. 28-30 and the numeric blocks of Sec. 4.3 exactly as printed, and their comparison with the derivation.

Eq. 28 puts the ``8E`` block first, i.e. it is the Hessian for the ordering ``x = (q_d, q_r)``;
:data:`READINGS` names the orderings/sign conventions under which the printed blocks are compared
with the derived Hessians (:mod:`isolator.model.quadratic`, :mod:`isolator.model.exact`).

References
----------
Zheng et al. (2023), Symmetry 15, 562, Eqs. 28-30 and Sec. 4.3.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import sympy as sp

from ..ledger import half_unit_last_digit
from .exact import X_SYMBOLS, leg_equation_exact

__all__ = [
    "printed_block_q12",
    "printed_block_q22",
    "printed_block_structure",
    "READINGS",
    "derived_blocks",
    "structure_comparison",
    "printed_numeric_entries",
]


def printed_block_q12(a_i: Sequence[Any], b_i: Sequence[Any]) -> sp.Matrix:
    r"""``Q_i12 = Q_i21^T`` exactly as printed in Eq. 29 (``A_i = a_i + b_i``, ``B_i = a_i - b_i``).

    Parameters
    ----------
    a_i, b_i : sequence of 3 sympy expressions
        Joints, mm.

    Returns
    -------
    sympy.Matrix, shape (4, 4)

    Notes
    -----
    .. math::
        Q_{i12} = 4\begin{bmatrix} 0 & A_z & -A_y & B_x\\ -A_z & 0 & A_x & B_y\\
        A_y & -A_x & 0 & B_z\\ -B_x & -B_y & -B_z & 0 \end{bmatrix}

    References
    ----------
    Zheng et al. (2023), Eq. 29.
    """
    ax, ay, az = (sp.sympify(v) for v in a_i)
    bx, by, bz = (sp.sympify(v) for v in b_i)
    Ax, Ay, Az = ax + bx, ay + by, az + bz
    Bx, By, Bz = ax - bx, ay - by, az - bz
    return sp.Matrix(
        [
            [0, 4 * Az, -4 * Ay, 4 * Bx],
            [-4 * Az, 0, 4 * Ax, 4 * By],
            [4 * Ay, -4 * Ax, 0, 4 * Bz],
            [-4 * Bx, -4 * By, -4 * Bz, 0],
        ]
    )


def printed_block_q22(a_i: Sequence[Any], b_i: Sequence[Any]) -> sp.Matrix:
    r"""``Q_i22`` exactly as printed in Eq. 30.

    The printed entries (1,2) and (2,1) read ``-4(a_iy b_ix + a b_ixiy)``; the garbled
    ``a b_ixiy`` is read as ``a_ix b_iy`` (the only reading that makes the pattern of entries
    (1,3) and (2,3) of the same matrix). Entries (2,3) and (3,2) are kept as printed,
    ``-4(a_iz b_iy - a_iy b_iz)``.

    Parameters
    ----------
    a_i, b_i : sequence of 3 sympy expressions
        Joints, mm.

    Returns
    -------
    sympy.Matrix, shape (4, 4)

    Notes
    -----
    .. math::
        Q_{i22} = \begin{bmatrix}
        4a\cdot b - 8a_xb_x & -4(a_yb_x + a_xb_y) & -4(a_zb_x + a_xb_z) & 4(a_zb_y - a_yb_z)\\
        -4(a_yb_x + a_xb_y) & 4a\cdot b - 8a_yb_y & -4(a_zb_y - a_yb_z) & 4(a_xb_z - a_zb_x)\\
        -4(a_zb_x + a_xb_z) & -4(a_zb_y - a_yb_z) & 4a\cdot b - 8a_zb_z & 4(a_yb_x - a_xb_y)\\
        4(a_zb_y - a_yb_z) & 4(a_xb_z - a_zb_x) & 4(a_yb_x - a_xb_y) & -4a\cdot b \end{bmatrix}

    References
    ----------
    Zheng et al. (2023), Eq. 30.
    """
    ax, ay, az = (sp.sympify(v) for v in a_i)
    bx, by, bz = (sp.sympify(v) for v in b_i)
    ab = ax * bx + ay * by + az * bz
    return sp.Matrix(
        [
            [4 * ab - 8 * ax * bx, -4 * (ay * bx + ax * by), -4 * (az * bx + ax * bz), 4 * (az * by - ay * bz)],
            [-4 * (ay * bx + ax * by), 4 * ab - 8 * ay * by, -4 * (az * by - ay * bz), 4 * (ax * bz - az * bx)],
            [-4 * (az * bx + ax * bz), -4 * (az * by - ay * bz), 4 * ab - 8 * az * bz, 4 * (ay * bx - ax * by)],
            [4 * (az * by - ay * bz), 4 * (ax * bz - az * bx), 4 * (ay * bx - ax * by), -4 * ab],
        ]
    )


def printed_block_structure(a_i: Sequence[Any], b_i: Sequence[Any]) -> dict[str, sp.Matrix]:
    r"""The blocks of Eq. 28 as printed: ``Q_i11 = 8E``, ``Q_i12`` (Eq. 29), ``Q_i21 = Q_i12^T``,
    ``Q_i22`` (Eq. 30), and the assembled 8 x 8 ``Q_i``.

    Parameters
    ----------
    a_i, b_i : sequence of 3 sympy expressions
        Joints, mm.

    Returns
    -------
    dict
        Keys ``"11", "12", "21", "22", "Q"``.

    Notes
    -----
    .. math:: Q_i = \begin{bmatrix} Q_{i11} & Q_{i12}\\ Q_{i21} & Q_{i22}\end{bmatrix}, \quad
        Q_{i11} = 8E^{4\times4}, \quad Q_{i21} = Q_{i12}^T

    References
    ----------
    Zheng et al. (2023), Eqs. 28-30.
    """
    q11 = 8 * sp.eye(4)
    q12 = printed_block_q12(a_i, b_i)
    q22 = printed_block_q22(a_i, b_i)
    q21 = q12.T
    full = sp.Matrix(sp.BlockMatrix([[q11, q12], [q21, q22]]).as_explicit())
    return {"11": q11, "12": q12, "21": q21, "22": q22, "Q": full}


READINGS: dict[str, str] = {
    "stated_x": "Hessian blocks for the stated x = (q_r, q_d): block 11 = q_r-q_r, block 12 = rows q_r, cols q_d",
    "swapped_x": "Hessian blocks for x = (q_d, q_r): block 11 = q_d-q_d, block 12 = rows q_d, cols q_r",
    "swapped_x_eq48": "as swapped_x with the Eq. 48 dual-part sign (q_d -> -q_d): cross blocks negated",
    "swapped_x_half": "as swapped_x for f = x^T Q x (no 1/2): all entries halved",
    "stated_x_eq48": "as stated_x with the Eq. 48 dual-part sign (q_d -> -q_d): cross blocks negated",
}


def derived_blocks(Q_i: Any, reading: str = "swapped_x") -> dict[str, Any]:
    """Split a derived 8 x 8 Hessian (order ``x = (q_r, q_d)``) into Eq. 28's blocks under a reading.

    Parameters
    ----------
    Q_i : sympy.Matrix or ndarray, shape (8, 8)
        Hessian for ``x = (q_r1, q_r2, q_r3, q_r0, q_d1, q_d2, q_d3, q_d0)``.
    reading : str
        One of :data:`READINGS`.

    Returns
    -------
    dict
        Keys ``"11", "12", "21", "22"``, 4 x 4 blocks of the same type as ``Q_i``.

    References
    ----------
    Zheng et al. (2023), Eq. 28.
    """
    if reading not in READINGS:
        raise ValueError(f"reading must be one of {', '.join(READINGS)}; got {reading!r}")
    is_sym = isinstance(Q_i, sp.MatrixBase)
    M = Q_i if is_sym else np.asarray(Q_i, dtype=float)

    def blk(r: int, c: int) -> Any:
        sub = M[4 * r : 4 * r + 4, 4 * c : 4 * c + 4]
        return sp.Matrix(sub) if is_sym else np.array(sub)

    rr, rd, dr, dd = blk(0, 0), blk(0, 1), blk(1, 0), blk(1, 1)
    if reading.startswith("stated_x"):
        out = {"11": rr, "12": rd, "21": dr, "22": dd}
    else:
        out = {"11": dd, "12": dr, "21": rd, "22": rr}
    if reading.endswith("eq48"):
        out["12"], out["21"] = -out["12"], -out["21"]
    if reading.endswith("half"):
        out = {k: v / 2 for k, v in out.items()}
    return out


def structure_comparison() -> dict[str, Any]:
    r"""Compare Eqs. 28-30 as printed with the exact derivation, for symbolic ``a_i``, ``b_i``.

    Returns
    -------
    dict
        ``entries``: one row per entry of blocks 11, 12, 22 and reading (``stated_x``,
        ``swapped_x``) with ``printed``, ``derived``, ``difference`` (exact, expanded) and
        ``match``; ``summary``: exact booleans (derived blocks antisymmetric/symmetric, printed
        Q_i22 symmetric, which reading matches all entries, the mismatching entries).

    Notes
    -----
    All comparisons are exact polynomial identities in the symbols
    ``a_x, a_y, a_z, b_x, b_y, b_z`` (``sympy.expand(printed - derived) == 0``).

    References
    ----------
    Zheng et al. (2023), Eqs. 26-30.
    """
    av = sp.symbols("a_x a_y a_z", real=True)
    bv = sp.symbols("b_x b_y b_z", real=True)
    f = leg_equation_exact(av, bv, sp.Symbol("l", positive=True))
    H = sp.hessian(f, X_SYMBOLS)
    printed = printed_block_structure(av, bv)
    entries = []
    mism: dict[str, list[tuple[str, int, int]]] = {}
    for reading in ("stated_x", "swapped_x"):
        der = derived_blocks(H, reading)
        mism[reading] = []
        for blk in ("11", "12", "21", "22"):
            for r in range(4):
                for c in range(4):
                    p, d = printed[blk][r, c], der[blk][r, c]
                    diff = sp.expand(p - d)
                    ok = diff == 0
                    if not ok:
                        mism[reading].append((blk, r + 1, c + 1))
                    entries.append(
                        {
                            "reading": reading,
                            "block": f"Q_i{blk}",
                            "row": r + 1,
                            "col": c + 1,
                            "printed": str(p),
                            "derived": str(d),
                            "difference": str(diff),
                            "match": bool(ok),
                        }
                    )
    der = derived_blocks(H, "swapped_x")
    summary = {
        "hessian_symmetric": sp.expand(H - H.T) == sp.zeros(8),
        "qd_qd_block_is_8I": sp.expand(H[4:, 4:] - 8 * sp.eye(4)) == sp.zeros(4),
        "qr_qr_block_is_8I": sp.expand(H[:4, :4] - 8 * sp.eye(4)) == sp.zeros(4),
        "derived_Q12_antisymmetric": sp.expand(der["12"] + der["12"].T) == sp.zeros(4),
        "derived_Q21_equals_Q12_T": sp.expand(der["21"] - der["12"].T) == sp.zeros(4),
        "derived_Q22_symmetric": sp.expand(der["22"] - der["22"].T) == sp.zeros(4),
        "printed_Q22_symmetric": sp.expand(printed["22"] - printed["22"].T) == sp.zeros(4),
        "printed_Q12_antisymmetric": sp.expand(printed["12"] + printed["12"].T) == sp.zeros(4),
        "mismatches_stated_x": mism["stated_x"],
        "mismatches_swapped_x": mism["swapped_x"],
        "derived_Q22_23": str(der["22"][1, 2]),
        "printed_Q22_23": str(printed["22"][1, 2]),
    }
    return {"entries": entries, "summary": summary}


def _parse_printed(text: str) -> list[list[float]]:
    import ast

    rows = ast.literal_eval(text)
    return [list(r) for r in rows]


def printed_numeric_entries(registry: Mapping[str, Any]) -> list[dict[str, Any]]:
    """Entries of the Sec. 4.3 blocks (claims K6, K7, K8) with their placement in a 4 x 4 block.

    Parameters
    ----------
    registry : mapping
        The claims registry (``claims`` list), as from :func:`isolator.ledger.load_registry`.

    Returns
    -------
    list of dict
        ``claim, block (e.g. "Q_412"), joint (1-based), part ("12"/"22"), row, col (1-based),
        paper_value, tolerance, placement`` where ``placement`` is ``"as_printed"`` or, for the
        malformed ``Q_522``, how the entry was placed. ``row``/``col`` are ``None`` for an entry
        whose position cannot be determined.

    Notes
    -----
    ``Q_522`` is printed as rows of 3, 3, 3, 3 entries and a lone ``-73429`` (13 numbers for 16
    places). Rows 1, 3, 4 of the print are read as the first three entries of rows 1, 3, 4 and the
    lone number as entry (4,4); row 2's first two numbers as (2,1), (2,2). Row 2's third number
    (``-3020``) cannot be placed: at position (2,3) it would contradict (3,2) = 1332 printed in the
    symmetric matrix, and -3020 is the magnitude the fourth column shows in ``Q_622``. It is
    reported with ``row = col = None``. Entries (1,4), (2,3), (2,4), (3,4) are not printed.

    References
    ----------
    Zheng et al. (2023), Sec. 4.3.
    """
    claims = {c["id"]: c for c in registry["claims"]}
    out: list[dict[str, Any]] = []

    def add(claim: str, block: str, rows: list[list[Any]], placement: str) -> None:
        joint, part = int(block[2]), block[3:]
        for r, row in enumerate(rows):
            for c, v in enumerate(row):
                out.append(
                    {
                        "claim": claim,
                        "block": block,
                        "joint": joint,
                        "part": part,
                        "row": r + 1,
                        "col": c + 1,
                        "paper_value": float(v),
                        "tolerance": half_unit_last_digit(v),
                        "placement": placement,
                    }
                )

    for cid, blocks in (("K6", ("Q_412", "Q_422")), ("K7", ("Q_512",)), ("K8", ("Q_612", "Q_622"))):
        pv = claims[cid]["paper_value"]
        for blk in blocks:
            add(cid, blk, pv[blk], "as_printed")
    rows = _parse_printed(claims["K7"]["paper_value"]["Q_522_as_printed"])
    if [len(r) for r in rows] != [3, 3, 3, 3, 1]:
        raise ValueError(f"unexpected layout of Q_522 as printed: {rows}")
    placed = [
        (1, 1, rows[0][0]), (1, 2, rows[0][1]), (1, 3, rows[0][2]),
        (2, 1, rows[1][0]), (2, 2, rows[1][1]),
        (3, 1, rows[2][0]), (3, 2, rows[2][1]), (3, 3, rows[2][2]),
        (4, 1, rows[3][0]), (4, 2, rows[3][1]), (4, 3, rows[3][2]),
        (4, 4, rows[4][0]),
    ]  # fmt: skip
    for r, c, v in placed:
        out.append(
            {
                "claim": "K7", "block": "Q_522", "joint": 5, "part": "22", "row": r, "col": c,
                "paper_value": float(v), "tolerance": half_unit_last_digit(v),
                "placement": "malformed print: row-wise, first entries of each printed row",
            }
        )  # fmt: skip
    out.append(
        {
            "claim": "K7", "block": "Q_522", "joint": 5, "part": "22", "row": None, "col": None,
            "paper_value": float(rows[1][2]), "tolerance": half_unit_last_digit(rows[1][2]),
            "placement": "malformed print: third number of printed row 2, position undeterminable",
        }
    )  # fmt: skip
    return out
