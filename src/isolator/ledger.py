"""The claims ledger: paper values beside reproduced values, with a verdict and its evidence.

Each stage decides the claims it can and writes its verdicts file (``results/<stage>/verdicts.json``)
with :func:`write_verdicts`; :func:`build_ledger` merges those files with the registry (paper values
only) into the ledger, written by :func:`write_ledger` (``results/claims/claims.csv``) and read back by
:func:`read_ledger`. A claim no stage has decided yet is ``pending``.
"""

from __future__ import annotations

import csv
import json
import math
import os
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import asdict, dataclass, field
from io import StringIO
from typing import Any

import numpy as np
import yaml

from .io import atomic_write_text, to_jsonable

__all__ = [
    "VERDICTS",
    "LEDGER_COLUMNS",
    "Verdict",
    "apply_errata_in_force",
    "load_registry",
    "write_verdicts",
    "read_verdicts",
    "build_ledger",
    "write_ledger",
    "read_ledger",
    "verdict_counts",
    "ERRATA_COLUMNS",
    "under_reading",
    "under_printed",
    "load_errata",
    "errata_table",
    "write_errata",
    "errata_counts",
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
    "reproduced_under",
    "error_under",
    "verdict_under_errata",
    "under",
)
#: Columns of ``results/claims/errata.csv`` (:func:`errata_table`).
ERRATA_COLUMNS = (
    "id",
    "key",
    "location",
    "printed",
    "reading",
    "plausible",
    "claims",
    "rescues",
    "breaks",
    "unchanged",
    "in_force",
    "evidence",
)
_ERRATUM_KEYS = ("id", "key", "location", "printed", "reading", "plausible", "claims")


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
    under : dict
        The claim re-decided under alternative readings (errata of ``config/errata.yaml``): reading key
        (an erratum's ``key``, or several joined by ``+`` when they act together) -> ``{value, error,
        tolerance, verdict, note}`` from :func:`under_reading`, with the SAME tolerance as ``verdict``.
        Computed by the stage that decides the claim; empty where no erratum touches it.
    """

    id: str
    reproduced_value: Any
    verdict: str
    evidence: str
    abs_error: float | None = None
    tolerance: float | None = None
    under: dict[str, dict[str, Any]] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.verdict not in VERDICTS:
            raise ValueError(f"verdict of {self.id} must be one of {VERDICTS}; got {self.verdict!r}")
        if not self.evidence.strip():
            raise ValueError(f"verdict of {self.id} needs evidence")
        for key, u in self.under.items():
            missing = {"value", "error", "tolerance", "verdict", "note"} - set(u)
            if missing or u["verdict"] not in VERDICTS:
                raise ValueError(f"verdict of {self.id}: reading {key!r} needs value, error, tolerance, verdict, note")


def under_reading(
    value: Any, error: float | None, tolerance: float | None, note: str, verdict: str | None = None
) -> dict[str, Any]:
    """One entry of :attr:`Verdict.under`: the claim's value under a reading and its verdict.

    ``verdict`` defaults to :func:`verdict_within` of ``error`` and ``tolerance`` (both required then);
    pass it for a non-numeric claim. ``note`` says in a few words what was evaluated.
    """
    if verdict is None:
        if error is None or tolerance is None:
            raise ValueError("under_reading: a numeric reading needs error and tolerance (or pass verdict)")
        verdict = verdict_within(float(error), float(tolerance))
    return {
        "value": value,
        "error": None if error is None else float(error),
        "tolerance": None if tolerance is None else float(tolerance),
        "verdict": verdict,
        "note": note,
    }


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


def under_printed(value: Any, ours: Any, paper: Any, note: str) -> dict[str, Any]:
    """An :attr:`Verdict.under` entry from :func:`compare_printed` of ``ours`` with the printed ``paper``
    values (each at its printed precision, the same rule as the printed verdict)."""
    cmp = compare_printed(ours, paper)
    verdict = "reproduced" if cmp.passed else "not_reproduced"
    return under_reading(value, cmp.worst_error, cmp.worst_tolerance, note, verdict)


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


def load_errata(path: str | os.PathLike[str], registry: Mapping[str, Any]) -> list[dict[str, Any]]:
    """Read the errata registry (``config/errata.yaml``) and check it against the claims registry.

    Each erratum has exactly the keys ``id, key, location, printed, reading, plausible, claims``;
    ids and keys are unique, ``key`` has no ``+`` and every claim id exists in ``registry``.
    """
    with open(path, encoding="utf-8") as fh:
        doc = yaml.safe_load(fh)
    if not isinstance(doc, Mapping) or set(doc) != {"errata"} or not isinstance(doc["errata"], list):
        raise ValueError(f"{path}: errata registry needs exactly one top-level 'errata' list")
    known = {c["id"] for c in registry["claims"]}
    out, ids, keys = [], set(), set()
    for e in doc["errata"]:
        if not isinstance(e, Mapping) or set(e) != set(_ERRATUM_KEYS):
            got = sorted(e) if isinstance(e, Mapping) else e
            raise ValueError(f"{path}: an erratum needs exactly the keys {list(_ERRATUM_KEYS)}; got {got}")
        if e["id"] in ids or e["key"] in keys or "+" in str(e["key"]):
            raise ValueError(f"{path}: erratum {e['id']} repeats an id or key, or its key contains '+'")
        bad = [c for c in e["claims"] if c not in known]
        if bad or not e["claims"]:
            raise ValueError(f"{path}: erratum {e['id']} touches no claim or unknown claims {bad}")
        ids.add(e["id"])
        keys.add(e["key"])
        out.append({k: e[k] for k in _ERRATUM_KEYS})
    return out


def _errata_sets(v: Verdict, errata: Sequence[Mapping[str, Any]]) -> dict[frozenset[str], dict[str, Any]]:
    """The verdict's ``under`` entries keyed by sets of erratum ids, checked against the registry."""
    by_key = {e["key"]: e for e in errata}
    out = {}
    for key, u in v.under.items():
        parts = key.split("+")
        unknown = [p for p in parts if p not in by_key]
        if unknown:
            raise ValueError(f"claim {v.id}: reading {key!r} names no erratum of the errata registry ({unknown})")
        stray = [by_key[p]["id"] for p in parts if v.id not in by_key[p]["claims"]]
        if stray:
            raise ValueError(f"claim {v.id}: evaluated under {stray}, which do not list {v.id} among their claims")
        out[frozenset(by_key[p]["id"] for p in parts)] = u
    for e in errata:
        if v.id in e["claims"] and frozenset([e["id"]]) not in out:
            raise ValueError(
                f"erratum {e['id']} touches claim {v.id}, but the stage deciding {v.id} did not evaluate "
                f"reading {e['key']!r} (an erratum must be derived, not asserted)"
            )
    return out


def _id_order(ids: frozenset[str]) -> tuple[int, list[str]]:
    return len(ids), sorted(ids, key=lambda i: (len(i), i))


def _join(ids: Iterable[str]) -> str:
    return "+".join(sorted(ids, key=lambda i: (len(i), i)))


def _under_columns(v: Verdict | None, errata: Sequence[Mapping[str, Any]] | None) -> dict[str, str]:
    """``reproduced_under, error_under, verdict_under_errata, under`` of one ledger row."""
    if v is None or errata is None:
        return {"reproduced_under": "", "error_under": "", "verdict_under_errata": "pending" if v is None else v.verdict,
                "under": "{}"}  # fmt: skip
    sets = _errata_sets(v, errata)
    under = {_join(k): {f: u[f] for f in ("verdict", "error", "tolerance", "note")} for k, u in sets.items()}
    if v.verdict == "reproduced":
        best, err, verdict = frozenset(), v.abs_error, "reproduced"
    else:
        ok = sorted((k for k, u in sets.items() if u["verdict"] == "reproduced"), key=_id_order)
        if ok:
            best, err, verdict = ok[0], sets[ok[0]]["error"], "reproduced"
        else:
            # no set rescues it: the error of the closest reading, the claim as printed (the empty set) included
            cands = [(frozenset(), {"error": v.abs_error, "tolerance": v.tolerance}), *sets.items()]
            numeric = [(u["error"] / u["tolerance"] if u["tolerance"] else math.inf, _id_order(k), u["error"])
                       for k, u in cands if u["error"] is not None]  # fmt: skip
            best, err, verdict = frozenset(), (min(numeric)[2] if numeric else None), v.verdict
    return {
        "reproduced_under": _join(best),
        "error_under": "" if err is None else repr(float(err)),
        "verdict_under_errata": verdict,
        "under": json.dumps(to_jsonable(under), sort_keys=True),
    }


def build_ledger(
    registry: Mapping[str, Any],
    verdict_files: Sequence[str | os.PathLike[str]],
    errata: Sequence[Mapping[str, Any]] | None = None,
) -> list[dict]:
    """Merge stage verdicts with the registry: one row per registry claim, in registry order.

    ``verdict`` is the claim as printed. With ``errata`` (:func:`load_errata`), each row also gets
    ``reproduced_under`` (the smallest set of erratum ids, joined by ``+``, under which the stage found
    the claim reproduced within the same tolerance; empty if it is reproduced as printed or under no
    set), ``error_under`` (the error under that set; for a claim no set rescues, the error under its
    closest reading, the claim as printed counted as one), ``verdict_under_errata`` and ``under`` (JSON:
    every reading the stage evaluated).

    Raises
    ------
    ValueError
        A verdict names an id that is not in the registry, or two stages decide the same id; with
        ``errata``: a reading names no erratum or one that does not list the claim, or an erratum
        touches a decided claim whose stage did not evaluate it.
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
                **_under_columns(v, errata),
            }
        )
    return rows


def errata_table(errata: Sequence[Mapping[str, Any]], rows: Sequence[Mapping[str, Any]]) -> list[dict[str, str]]:
    """One row per erratum (:data:`ERRATA_COLUMNS`): the claims it rescues, breaks or leaves as they are.

    A claim touched by erratum E is *rescued* if it is not reproduced as printed and E belongs to its
    ``reproduced_under``; *broken* if it is reproduced as printed but not under E; otherwise
    *unchanged*. An erratum is in force for the whole paper only if it rescues a claim and breaks none.
    """
    by_id = {r["id"]: r for r in rows}
    out = []
    for e in errata:
        rescues, breaks, same, notes = [], [], [], []
        for cid in e["claims"]:
            r = by_id[cid]
            u = json.loads(r["under"] or "{}").get(e["id"])
            if r["verdict"] == "pending" or u is None:
                same.append(cid)
                notes.append(f"{cid}: not decided")
                continue
            if r["verdict"] != "reproduced" and e["id"] in r["reproduced_under"].split("+"):
                rescues.append(cid)
            elif r["verdict"] == "reproduced" and u["verdict"] != "reproduced":
                breaks.append(cid)
            else:
                same.append(cid)
            err = "" if u["error"] is None else f", error {u['error']:.3g} (tolerance {u['tolerance']:.3g})"
            notes.append(f"{cid}: {u['note']} -> {u['verdict']}{err}")
        in_force = (
            "yes" if rescues and not breaks else ("no: breaks " + " ".join(breaks) if breaks else "no: rescues none")
        )
        out.append({
            **{k: str(e[k]) for k in ("id", "key", "location", "printed", "reading", "plausible")},
            "claims": " ".join(e["claims"]), "rescues": " ".join(rescues), "breaks": " ".join(breaks),
            "unchanged": " ".join(same), "in_force": in_force, "evidence": "; ".join(notes),
        })  # fmt: skip
    return out


def apply_errata_in_force(rows: Sequence[dict[str, Any]], table: Sequence[Mapping[str, Any]]) -> None:
    """Make ``verdict_under_errata`` of every row follow the errata *in force* (:func:`errata_table`), in place.

    An erratum is in force for the whole paper or not at all: a claim is reproduced under the errata if it is
    reproduced as printed and no erratum in force breaks it, or its ``reproduced_under`` uses only errata in
    force. A claim rescued only by an erratum that breaks another claim (e.g. one counting of iterations for
    F2 and F3) stays not reproduced; ``reproduced_under`` still names that set.
    """
    force = {t["id"] for t in table if t["in_force"] == "yes"}
    broken = {c for t in table if t["id"] in force for c in t["breaks"].split()}
    for r in rows:
        if r["verdict"] == "pending":
            continue
        under = set(filter(None, r.get("reproduced_under", "").split("+")))
        ok = (r["verdict"] == "reproduced" and r["id"] not in broken) or (bool(under) and under <= force)
        r["verdict_under_errata"] = "reproduced" if ok else "not_reproduced"


def write_errata(path: str | os.PathLike[str], table: Sequence[Mapping[str, Any]]) -> None:
    """Write :func:`errata_table` rows as CSV with :data:`ERRATA_COLUMNS` (atomically)."""
    _write_rows(path, table, ERRATA_COLUMNS)


def _write_rows(path: str | os.PathLike[str], rows: Sequence[Mapping[str, Any]], columns: Sequence[str]) -> None:
    buf = StringIO()
    w = csv.DictWriter(buf, fieldnames=list(columns), lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: r[k] for k in columns})
    atomic_write_text(path, buf.getvalue())


def errata_counts(rows: Sequence[Mapping[str, Any]], table: Sequence[Mapping[str, Any]]) -> dict[str, int]:
    """Reproduced claims as printed, under the errata in force, and under any erratum.

    ``in_force``: a claim counts if it is reproduced as printed and no erratum in force breaks it, or
    its ``reproduced_under`` uses only errata in force. ``any``: reproduced as printed or under some set
    (errata that break another claim included).
    """
    force = {t["id"] for t in table if t["in_force"] == "yes"}
    broken = {c for t in table if t["id"] in force for c in t["breaks"].split()}
    printed = sum(r["verdict"] == "reproduced" for r in rows)
    any_ = sum(r["verdict"] == "reproduced" or bool(r.get("reproduced_under")) for r in rows)
    in_force = 0
    for r in rows:
        under = set(filter(None, r.get("reproduced_under", "").split("+")))
        if (r["verdict"] == "reproduced" and r["id"] not in broken) or (under and under <= force):
            in_force += 1
    return {"total": len(rows), "as_printed": printed, "in_force": in_force, "any": any_}


def write_ledger(path: str | os.PathLike[str], rows: Sequence[Mapping[str, Any]]) -> None:
    """Write ledger rows as CSV with :data:`LEDGER_COLUMNS` (atomically)."""
    _write_rows(path, rows, LEDGER_COLUMNS)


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
