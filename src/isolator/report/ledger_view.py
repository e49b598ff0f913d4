"""The claims ledger for display: formatted rows joined with the registry, and the summary's findings."""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from typing import Any

__all__ = ["ledger_table_rows", "findings", "short_value"]


def short_value(text: str, limit: int = 70) -> str:
    """A formatted value cut to ``limit`` characters on one line (``…`` marks the cut), for the compact table."""
    one = " ".join(str(text).split())
    return one if len(one) <= limit else one[: limit - 1].rstrip() + "…"


def _under_text(r: Mapping[str, str]) -> str:
    """The claim under the errata, in words: as printed, under E..., or not by any erratum tried."""
    v = r.get("verdict", "")
    under = r.get("reproduced_under", "")
    tried = sorted(json.loads(r.get("under") or "{}"))
    if v == "reproduced":
        return "as printed"
    if under and r.get("verdict_under_errata", "reproduced") != "reproduced":
        return "only under " + under.replace("+", " + ") + " (not in force: it breaks another claim)"
    if under:
        return "under " + under.replace("+", " + ")
    if tried:
        return "not under " + ", ".join(tried)
    return "no erratum tried"


def _format_value(text: str) -> str:
    """A ledger JSON cell as compact readable text (``key = value`` lines for a mapping)."""
    if text is None or text == "":
        return "—"
    try:
        value = json.loads(text)
    except (TypeError, ValueError):
        return str(text)
    if isinstance(value, Mapping):
        return "\n".join(f"{k} = {_compact(v)}" for k, v in value.items())
    return _compact(value)


def _compact(value: Any) -> str:
    if isinstance(value, str):
        return value
    if isinstance(value, float):
        return f"{value:.7g}"
    if isinstance(value, list):
        return "[" + ", ".join(_compact(v) for v in value) + "]"
    if isinstance(value, Mapping):
        return "{" + ", ".join(f"{k}: {_compact(v)}" for k, v in value.items()) + "}"
    return json.dumps(value)


def _format_number(text: str) -> str:
    if text is None or text == "":
        return "—"
    try:
        return f"{float(text):.3g}"
    except ValueError:
        return str(text)


def ledger_table_rows(rows: Sequence[Mapping[str, str]], registry: Mapping[str, Any]) -> list[dict[str, str]]:
    """Ledger rows joined with the registry's ``where``, values formatted for display.

    Raises
    ------
    ValueError
        The ledger and the registry do not hold the same claim ids (a stale ledger).
    """
    where = {c["id"]: " ".join(str(c.get("where", "")).split()) for c in registry["claims"]}
    ids = [r["id"] for r in rows]
    unknown = sorted(set(ids) - set(where))
    absent = sorted(set(where) - set(ids))
    if unknown or absent:
        raise ValueError(
            f"ledger and registry disagree: ids not in the registry {unknown}, registry ids not in the ledger {absent}"
        )
    out = [
        {
            "id": r["id"],
            "where": where[r["id"]],
            "statement": r["quantity"],
            "paper_value": _format_value(r["paper_value"]),
            "reproduced_value": _format_value(r["reproduced_value"]),
            "abs_error": _format_number(r["abs_error"]),
            "tolerance": _format_number(r["tolerance"]),
            "verdict": r["verdict"],
            "evidence": r["evidence"],
            "reproduced_under": r.get("reproduced_under", ""),
            "error_under": _format_number(r.get("error_under", "")),
            "verdict_under_errata": r.get("verdict_under_errata") or r["verdict"],
            "under_text": _under_text(r),
            "under": json.loads(r.get("under") or "{}"),
        }
        for r in rows
    ]
    for r in out:
        r["paper_short"], r["ours_short"] = short_value(r["paper_value"]), short_value(r["reproduced_value"])
        r["evidence_short"] = short_value(r["evidence"], 240)
    return out


def findings(table_rows: Sequence[Mapping[str, str]], meta: Mapping[str, Any] | None = None) -> list[dict[str, Any]]:
    """The summary's findings.

    With ``meta`` (the parsed sections file, :func:`isolator.report.sections.load_sections`), its ranked
    ``findings`` list: each item is ``{"topic": ..., "claims": [ledger row, ...]}`` with the rows of the
    claim ids it names, so the verdict and evidence shown are the computed ones. Without ``meta``: one item per
    ``not_reproduced`` claim, then per ``inconclusive`` claim (``topic`` = the claim's statement).
    """
    by_id = {r["id"]: dict(r) for r in table_rows}
    if meta is not None and meta.get("findings"):
        return [{"topic": f["topic"], "claims": [by_id[c] for c in f["claims"]]} for f in meta["findings"]]
    order = ("not_reproduced", "inconclusive")
    return [{"topic": r["statement"], "claims": [dict(r)]} for v in order for r in table_rows if r["verdict"] == v]
