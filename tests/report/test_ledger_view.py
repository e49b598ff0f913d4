"""isolator.report.ledger_view: the ledger for display, and the summary's counts and findings."""

from __future__ import annotations

import csv
from collections import Counter

import pytest

from isolator.ledger import load_registry, read_ledger
from isolator.report.ledger_view import findings, ledger_table_rows
from isolator.report.sections import load_sections

from .conftest import REGISTRY, SECTIONS, esc, fake_ledger, write_report


def test_summary_counts_equal_ledger(report):
    with open(report["ledger"], newline="", encoding="utf-8") as fh:
        expected = Counter(r["verdict"] for r in csv.DictReader(fh))
    shown = report["parsed"].counts
    assert set(shown) == {"reproduced", "not_reproduced", "inconclusive", "pending"}
    assert shown == {v: expected.get(v, 0) for v in shown}
    assert shown == report["counts"]
    assert shown["not_reproduced"] == 2 and shown["inconclusive"] == 1 and shown["reproduced"] == 1


def test_summary_findings_are_the_ranked_claims_with_computed_verdicts(report):
    summary = report["html"].split('id="summary"')[1].split('id="ledger"')[0]
    meta = load_sections(SECTIONS)
    rows = {r["id"]: r for r in read_ledger(report["ledger"])}
    items = summary.split('<li class="finding">')[1:]
    assert len(items) == len(meta["findings"]) == 3
    for item, finding in zip(items, meta["findings"], strict=True):
        for cid in finding["claims"]:
            r = rows[cid]
            assert f'href="#claim-{cid}"' in item
            assert f"badge verdict-{r['verdict']}" in item.split(f'href="#claim-{cid}"')[1][:80]
            if r["evidence"]:
                assert esc(r["evidence"]) in item
    # every claim id is reachable from the summary, grouped under its verdict
    for cid in rows:
        assert f'href="#claim-{cid}"' in summary
    assert "&lt;fake&gt;" in report["html"] and "<fake>" not in report["html"]


def test_table_rows_format_values_and_findings_without_metadata(tmp_path):
    registry = load_registry(REGISTRY)
    rows = read_ledger(fake_ledger(tmp_path))
    table = ledger_table_rows(rows, registry)
    assert [r["id"] for r in table] == [c["id"] for c in registry["claims"]]
    first = table[0]
    assert first["reproduced_value"] == "theta_deg = 33.69"
    assert (first["abs_error"], first["tolerance"]) == ("0.31", "0.5")
    assert table[4]["reproduced_value"] == "—" and table[4]["verdict"] == "pending"
    # no sections metadata: the not_reproduced claims first, then the inconclusive one
    items = findings(table)
    assert [i["claims"][0]["verdict"] for i in items] == ["not_reproduced", "not_reproduced", "inconclusive"]
    assert items[0]["topic"] == first["statement"]


def test_stale_ledger_is_refused(tmp_path):
    ledger = fake_ledger(tmp_path)
    rows = list(csv.DictReader(open(ledger, newline="", encoding="utf-8")))
    rows[0]["id"] = "ZZ9"
    with open(ledger, "w", newline="", encoding="utf-8") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    with pytest.raises(ValueError, match="ledger and registry disagree"):
        write_report(tmp_path / "index.html", ledger, [])


def test_table_rows_say_each_claim_under_the_errata(tmp_path):
    registry = load_registry(REGISTRY)
    rows = read_ledger(fake_ledger(tmp_path))
    under = '{"E4": {"verdict": "reproduced", "error": 0.02, "tolerance": 0.05, "note": "x"}}'
    rows[0].update(verdict="not_reproduced", reproduced_under="E4+E5", error_under="0.02", under=under,
                   verdict_under_errata="reproduced")
    rows[1].update(verdict="not_reproduced", reproduced_under="", under=under.replace('"reproduced"', '"not_reproduced"'))
    rows[2].update(verdict="reproduced")
    rows[3].update(verdict="not_reproduced", reproduced_under="", under="{}")
    table = ledger_table_rows(rows, registry)
    assert [t["under_text"] for t in table[:4]] == ["under E4 + E5", "not under E4", "as printed", "no erratum tried"]
    assert table[0]["error_under"] == "0.02" and table[0]["under"]["E4"]["tolerance"] == 0.05
    # rescued only by an erratum that is not in force (it breaks another claim): said so
    rows[0]["verdict_under_errata"] = "not_reproduced"
    assert ledger_table_rows(rows, registry)[0]["under_text"] == "only under E4 + E5 (not in force: it breaks another claim)"
    rows[0]["verdict_under_errata"] = "reproduced"
    long = "x" * 200
    rows[0]["reproduced_value"] = '{"v": "' + long + '"}'
    short = ledger_table_rows(rows, registry)[0]["ours_short"]
    assert len(short) == 70 and short.endswith("…") and short.startswith("v = xxx")
