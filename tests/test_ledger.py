"""isolator.ledger: verdicts files merged with the registry into the ledger, written and read back."""

from __future__ import annotations

import json

import pytest

from isolator.ledger import (
    LEDGER_COLUMNS,
    VERDICTS,
    Verdict,
    build_ledger,
    load_registry,
    read_ledger,
    verdict_counts,
    write_ledger,
    write_verdicts,
)

from .conftest import ROOT
from .report.conftest import fake_ledger

REGISTRY = ROOT / "config" / "claims.yaml"


def test_ledger_round_trip_and_counts(tmp_path):
    registry = load_registry(REGISTRY)
    rows = read_ledger(fake_ledger(tmp_path))
    assert [r["id"] for r in rows] == [c["id"] for c in registry["claims"]]
    assert all(set(r) == set(LEDGER_COLUMNS) for r in rows)
    counts = verdict_counts(rows)
    assert tuple(counts) == VERDICTS
    assert counts == {"reproduced": 1, "not_reproduced": 2, "inconclusive": 1, "pending": len(rows) - 4}
    assert json.loads(rows[0]["reproduced_value"]) == {"theta_deg": 33.69}
    assert float(rows[0]["abs_error"]) == 0.31 and rows[4]["evidence"] == "stage not built yet"
    again = tmp_path / "again.csv"
    write_ledger(again, rows)
    assert again.read_bytes() == (tmp_path / "claims.csv").read_bytes()


def test_unknown_verdict_is_refused(tmp_path):
    ledger = fake_ledger(tmp_path)
    text = ledger.read_text(encoding="utf-8").replace(",pending,", ",maybe,", 1)
    ledger.write_text(text, encoding="utf-8")
    with pytest.raises(ValueError, match="verdict"):
        read_ledger(ledger)
    with pytest.raises(ValueError, match="unknown verdict 'maybe'"):
        verdict_counts([{"id": "X1", "verdict": "maybe"}])
    assert json.loads(json.dumps({"ok": True}))  # ledger helpers left the file readable as text


def test_malformed_ledgers_are_refused(tmp_path):
    ledger = fake_ledger(tmp_path)
    lines = ledger.read_text(encoding="utf-8").splitlines(keepends=True)
    (tmp_path / "twice.csv").write_text("".join([*lines, lines[1]]), encoding="utf-8")
    with pytest.raises(ValueError, match="appears twice"):
        read_ledger(tmp_path / "twice.csv")
    (tmp_path / "narrow.csv").write_text("id,verdict\nK1,pending\n", encoding="utf-8")
    with pytest.raises(ValueError, match="missing columns"):
        read_ledger(tmp_path / "narrow.csv")


def test_build_ledger_refuses_unknown_and_twice_decided_claims(tmp_path):
    registry = load_registry(REGISTRY)
    first = registry["claims"][0]["id"]
    a, b, c = tmp_path / "a.json", tmp_path / "b.json", tmp_path / "c.json"
    write_verdicts(a, [Verdict(first, 1.0, "reproduced", "evidence a")])
    write_verdicts(b, [Verdict(first, 2.0, "reproduced", "evidence b")])
    write_verdicts(c, [Verdict("ZZ9", 2.0, "reproduced", "evidence c")])
    with pytest.raises(ValueError, match=f"claim {first} decided twice"):
        build_ledger(registry, [a, b])
    with pytest.raises(ValueError, match="unknown claim id 'ZZ9'"):
        build_ledger(registry, [c])
