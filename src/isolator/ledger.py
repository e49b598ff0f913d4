"""The claims ledger: paper values beside reproduced values, with a verdict and its evidence.

Each stage decides the claims it can and writes its verdicts file (``results/<stage>/verdicts.json``)
with :func:`write_verdicts`; :func:`build_ledger` merges those files with the registry (paper values
only) into the ledger, written by :func:`write_ledger` (``results/claims/claims.csv``) and read back by
:func:`read_ledger`. A claim no stage has decided yet is ``pending``.
"""

from __future__ import annotations

import csv
import json
import os
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import asdict, dataclass
from io import StringIO
from typing import Any

import numpy as np
import yaml

from .io import atomic_write_text, to_jsonable

__all__ = [
    "VERDICTS",
    "LEDGER_COLUMNS",
    "Verdict",
    "load_registry",
    "write_verdicts",
    "read_verdicts",
    "build_ledger",
    "write_ledger",
    "read_ledger",
    "verdict_counts",
    "max_abs_error",
    "verdict_within",
    "paper_value",
    "half_unit_last_digit",
    "PrintedComparison",
    "compare_printed",
]

VERDICTS = ("reproduced", "not_reproduced", "inconclusive", "pending")
LEDGER_COLUMNS = (
    "id",
    "quantity",
    "paper_value",
    "reproduced_value",
    "abs_error",
    "tolerance",
    "verdict",
    "evidence",
)


@dataclass(frozen=True)
class Verdict:
    """One decided claim.

    Attributes
    ----------
    id : str
        Claim id of the registry (e.g. ``"S1"``).
    reproduced_value : Any
        Our value, JSON-serialisable (mapping with the same keys as the paper value where possible).
    verdict : str
        One of :data:`VERDICTS`.
    evidence : str
        One sentence: what was computed, which reading reproduces the paper if ours does not,
        and the artefact that holds it.
    abs_error : float or None
        Largest absolute difference to the paper value, where numeric.
    tolerance : float or None
        Tolerance declared from the precision the paper prints.
    """

    id: str
    reproduced_value: Any
    verdict: str
    evidence: str
    abs_error: float | None = None
    tolerance: float | None = None

    def __post_init__(self) -> None:
        if self.verdict not in VERDICTS:
            raise ValueError(f"verdict of {self.id} must be one of {VERDICTS}; got {self.verdict!r}")
        if not self.evidence.strip():
            raise ValueError(f"verdict of {self.id} needs evidence")


def max_abs_error(ours: Any, paper: Any) -> float:
    """Largest absolute element-wise difference between two equally shaped numeric values."""
    a = np.asarray(ours, dtype=float)
    b = np.asarray(paper, dtype=float)
    if a.shape != b.shape:
        raise ValueError(f"shapes differ: ours {a.shape}, paper {b.shape}")
    return float(np.max(np.abs(a - b))) if a.size else 0.0


def verdict_within(error: float, tolerance: float) -> str:
    """``reproduced`` if ``error <= tolerance`` else ``not_reproduced``."""
    return "reproduced" if error <= tolerance else "not_reproduced"


def load_registry(path: str | os.PathLike[str]) -> dict[str, Any]:
    """Read the claims registry (``inputs`` and ``claims``) and check ids are unique."""
    with open(path, encoding="utf-8") as fh:
        reg = yaml.safe_load(fh)
    if not isinstance(reg, Mapping) or "claims" not in reg:
        raise ValueError(f"{path}: claims registry needs a top-level 'claims' list")
    ids = [c["id"] for c in reg["claims"]]
    dup = {i for i in ids if ids.count(i) > 1}
    if dup:
        raise ValueError(f"{path}: duplicate claim ids {sorted(dup)}")
    return dict(reg)


def write_verdicts(path: str | os.PathLike[str], verdicts: Iterable[Verdict]) -> None:
    """Write a stage's verdicts as JSON (atomically)."""
    rows = [to_jsonable(asdict(v)) for v in verdicts]
    atomic_write_text(path, json.dumps(rows, indent=2, sort_keys=True) + "\n")


def read_verdicts(path: str | os.PathLike[str]) -> list[Verdict]:
    """Read a verdicts file written by :func:`write_verdicts`."""
    with open(path, encoding="utf-8") as fh:
        return [Verdict(**row) for row in json.load(fh)]


def build_ledger(registry: Mapping[str, Any], verdict_files: Sequence[str | os.PathLike[str]]) -> list[dict]:
    """Merge stage verdicts with the registry: one row per registry claim, in registry order.

    Raises
    ------
    ValueError
        A verdict names an id that is not in the registry, or two stages decide the same id.
    """
    claims = list(registry["claims"])
    known = {c["id"] for c in claims}
    decided: dict[str, tuple[Verdict, str]] = {}
    for f in verdict_files:
        for v in read_verdicts(f):
            if v.id not in known:
                raise ValueError(f"{f}: verdict for unknown claim id {v.id!r}")
            if v.id in decided:
                raise ValueError(f"claim {v.id} decided twice: {decided[v.id][1]} and {f}")
            decided[v.id] = (v, str(f))
    rows = []
    for c in claims:
        v = decided.get(c["id"], (None, ""))[0]
        rows.append(
            {
                "id": c["id"],
                "quantity": " ".join(str(c.get("says", "")).split()),
                "paper_value": json.dumps(to_jsonable(c.get("paper_value")), sort_keys=True),
                "reproduced_value": "" if v is None else json.dumps(v.reproduced_value, sort_keys=True),
                "abs_error": "" if v is None or v.abs_error is None else repr(float(v.abs_error)),
                "tolerance": "" if v is None or v.tolerance is None else repr(float(v.tolerance)),
                "verdict": "pending" if v is None else v.verdict,
                "evidence": "stage not built yet" if v is None else v.evidence,
            }
        )
    return rows


def write_ledger(path: str | os.PathLike[str], rows: Sequence[Mapping[str, Any]]) -> None:
    """Write ledger rows as CSV with :data:`LEDGER_COLUMNS` (atomically)."""
    buf = StringIO()
    w = csv.DictWriter(buf, fieldnames=list(LEDGER_COLUMNS), lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: r[k] for k in LEDGER_COLUMNS})
    atomic_write_text(path, buf.getvalue())


def read_ledger(path: str | os.PathLike[str]) -> list[dict[str, str]]:
    """Read a ledger written by :func:`write_ledger` (columns :data:`LEDGER_COLUMNS`).

    Raises
    ------
    ValueError
        A column is missing, an id repeats, or a verdict is not one of :data:`VERDICTS`.
    """
    with open(path, encoding="utf-8", newline="") as fh:
        reader = csv.DictReader(fh)
        missing = [c for c in LEDGER_COLUMNS if c not in (reader.fieldnames or [])]
        if missing:
            raise ValueError(f"ledger {path}: missing columns {missing}")
        rows = [dict(r) for r in reader]
    seen: set[str] = set()
    for r in rows:
        if r["id"] in seen:
            raise ValueError(f"ledger {path}: claim id {r['id']!r} appears twice")
        seen.add(r["id"])
        if r["verdict"] not in VERDICTS:
            raise ValueError(f"ledger {path}: claim {r['id']} has verdict {r['verdict']!r}, not one of {VERDICTS}")
    return rows


def verdict_counts(rows: Sequence[Mapping[str, Any]]) -> dict[str, int]:
    """Number of ledger rows per verdict, for every verdict of :data:`VERDICTS`."""
    counts = dict.fromkeys(VERDICTS, 0)
    for r in rows:
        if r["verdict"] not in counts:
            raise ValueError(f"claim {r['id']}: unknown verdict {r['verdict']!r}")
        counts[r["verdict"]] += 1
    return counts


def paper_value(registry: Mapping[str, Any], claim_id: str) -> Any:
    """The printed value of claim ``claim_id`` in the registry (raises KeyError if absent)."""
    for c in registry["claims"]:
        if c["id"] == claim_id:
            return c["paper_value"]
    raise KeyError(f"claim {claim_id!r} is not in the registry")


def half_unit_last_digit(value: float | str) -> float:
    """Half a unit in the last printed digit of a number as printed (``172.9`` -> 0.05, ``280`` -> 0.5)."""
    text = str(value).strip().lower()
    mant = text.split("e")[0]
    exp = int(text.split("e")[1]) if "e" in text else 0
    decimals = len(mant.split(".")[1]) if "." in mant else 0
    return 0.5 * 10.0 ** (exp - decimals)


@dataclass(frozen=True)
class PrintedComparison:
    """Element-wise comparison of our values with printed ones, each at its own printed precision.

    ``worst`` is the flat index of the element with the largest ``error / tolerance``; the
    ledger reports that element's error and tolerance (the binding one).
    """

    passed: bool
    max_abs_error: float
    worst: int
    worst_error: float
    worst_tolerance: float


def compare_printed(ours: Any, paper: Any) -> PrintedComparison:
    """Compare ``ours`` with the printed ``paper`` values element by element.

    Each printed number ``p`` is matched within :func:`half_unit_last_digit` of ``p``: the
    precision the paper prints, not a tuned tolerance.
    """
    flat_p = [v for v in np.ravel(np.asarray(paper, dtype=object))]
    a = np.ravel(np.asarray(ours, dtype=float))
    b = np.asarray([float(v) for v in flat_p])
    if a.shape != b.shape:
        raise ValueError(f"shapes differ: ours {a.shape}, paper {b.shape}")
    tol = np.asarray([half_unit_last_digit(v) for v in flat_p])
    err = np.abs(a - b)
    ratio = err / tol
    k = int(np.argmax(ratio))
    return PrintedComparison(bool(np.all(err <= tol)), float(err.max()), k, float(err[k]), float(tol[k]))
