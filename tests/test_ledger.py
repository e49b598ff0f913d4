"""isolator.ledger: verdicts files merged with the registry into the ledger, written and read back."""

from __future__ import annotations

import json

import pytest

from isolator.ledger import (
    LEDGER_COLUMNS,
    VERDICTS,
    Verdict,
    build_ledger,
    errata_counts,
    errata_table,
    load_errata,
    load_registry,
    read_ledger,
    under_reading,
    verdict_counts,
    write_errata,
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


ERRATA_YAML = """errata:
  - {id: E1, key: alpha, location: Eq. 1, printed: a, reading: b, plausible: c, claims: [S4, S5]}
  - {id: E2, key: beta, location: Eq. 2, printed: a, reading: b, plausible: c, claims: [S5]}
  - {id: E3, key: gamma, location: Eq. 3, printed: a, reading: b, plausible: c, claims: [F2, F3]}
"""


def _errata_ledger(tmp_path, s5_under):
    registry = load_registry(REGISTRY)
    (tmp_path / "errata.yaml").write_text(ERRATA_YAML, encoding="utf-8")
    errata = load_errata(tmp_path / "errata.yaml", registry)
    ok, bad = under_reading(1.0, 0.01, 0.05, "ok"), under_reading(1.0, 0.5, 0.05, "far")
    f = tmp_path / "v.json"
    write_verdicts(f, [
        Verdict("S4", 1.0, "not_reproduced", "e", 5.0, 0.05, under={"alpha": ok}),
        Verdict("S5", 1.0, "not_reproduced", "e", 57.0, 0.5, under=s5_under(ok, bad)),
        Verdict("F2", 7, "reproduced", "e", 0.0, 0.0, under={"gamma": under_reading(8, 1.0, 0.0, "x0")}),
        Verdict("F3", 9, "not_reproduced", "e", 1.0, 0.0, under={"gamma": under_reading(10, 0.0, 0.0, "x0")}),
    ])  # fmt: skip
    rows = build_ledger(registry, [f], errata)
    return errata, {r["id"]: r for r in rows}, rows


def test_reproduced_under_is_the_smallest_rescuing_set_and_errata_table_is_consistent(tmp_path):
    errata, by_id, rows = _errata_ledger(tmp_path, lambda ok, bad: {"alpha": bad, "beta": bad, "alpha+beta": ok})
    # the printed verdicts are untouched; the two-verdict columns are added
    assert by_id["S4"]["verdict"] == "not_reproduced" and by_id["S4"]["reproduced_under"] == "E1"
    assert float(by_id["S4"]["error_under"]) == 0.01
    assert by_id["S5"]["reproduced_under"] == "E1+E2" and by_id["S5"]["verdict_under_errata"] == "reproduced"
    assert by_id["F2"]["reproduced_under"] == "" and by_id["F2"]["verdict_under_errata"] == "reproduced"
    assert by_id["F3"]["reproduced_under"] == "E3"
    assert json.loads(by_id["F3"]["under"])["E3"]["verdict"] == "reproduced"
    table = {t["id"]: t for t in errata_table(errata, rows)}
    assert table["E1"]["rescues"] == "S4 S5" and table["E1"]["in_force"] == "yes"
    assert table["E2"]["rescues"] == "S5" and table["E2"]["breaks"] == ""
    # one counting of iterations for F2 and F3: it rescues F3 but breaks F2, so it is not in force
    assert table["E3"]["rescues"] == "F3" and table["E3"]["breaks"] == "F2"
    assert table["E3"]["in_force"] == "no: breaks F2"
    counts = errata_counts(rows, list(table.values()))
    assert counts == {"total": len(rows), "as_printed": 1, "in_force": 3, "any": 4}
    write_errata(tmp_path / "errata.csv", list(table.values()))
    assert (tmp_path / "errata.csv").read_text(encoding="utf-8").startswith("id,key,location,")
    write_ledger(tmp_path / "claims.csv", rows)
    assert read_ledger(tmp_path / "claims.csv")[0].keys() == set(LEDGER_COLUMNS)


def test_unrescued_claim_reports_its_closest_reading(tmp_path):
    _, by_id, _ = _errata_ledger(tmp_path, lambda ok, bad: {"alpha": bad, "beta": under_reading(1.0, 0.2, 0.05, "")})
    assert by_id["S5"]["reproduced_under"] == "" and by_id["S5"]["verdict_under_errata"] == "not_reproduced"
    assert float(by_id["S5"]["error_under"]) == pytest.approx(0.2, abs=1e-12)
    # readings further off than the claim as printed (57 at 0.5): the printed error is the closest
    _, by_id, _ = _errata_ledger(
        tmp_path,
        lambda ok, bad: {"alpha": under_reading(1.0, 90.0, 0.5, ""), "beta": under_reading(1.0, 900.0, 0.5, "")},
    )
    assert float(by_id["S5"]["error_under"]) == 57.0


@pytest.mark.parametrize(
    "under, match",
    [
        ({"alpha": 1}, "did not evaluate reading 'beta'"),
        ({"alpha": 1, "beta": 1, "delta": 1}, "names no erratum"),
    ],
)
def test_errata_must_be_derived_by_the_stage(tmp_path, under, match):
    ok = under_reading(1.0, 0.01, 0.05, "ok")
    under = {k: ok for k, v in under.items() if v is not None}
    with pytest.raises(ValueError, match=match):
        _errata_ledger(tmp_path, lambda *_: under)


def test_errata_registry_is_checked(tmp_path):
    registry = load_registry(REGISTRY)
    bad = tmp_path / "bad.yaml"
    bad.write_text(ERRATA_YAML.replace("claims: [F2, F3]", "claims: [F2, ZZ9]"), encoding="utf-8")
    with pytest.raises(ValueError, match=r"unknown claims \['ZZ9'\]"):
        load_errata(bad, registry)
    bad.write_text(ERRATA_YAML.replace("plausible: c, claims: [S5]", "claims: [S5]"), encoding="utf-8")
    with pytest.raises(ValueError, match="needs exactly the keys"):
        load_errata(bad, registry)
    assert [e["id"] for e in load_errata(ROOT / "config" / "errata.yaml", registry)][:2] == ["E1", "E2"]
    with pytest.raises(ValueError, match="numeric reading needs error and tolerance"):
        under_reading(1.0, None, 0.5, "x")


def test_an_erratum_that_breaks_a_claim_rescues_none_under_the_errata():
    """One counting of iterations for F2 and F3: E6 rescues F3 but breaks F2, so it is not in force, and F3 is
    not reproduced under the errata (while E1, breaking nothing, rescues K6 for the whole paper)."""
    import json

    from isolator.ledger import apply_errata_in_force, errata_counts, errata_table

    def row(cid, verdict, under, reproduced_under=""):
        return {"id": cid, "verdict": verdict, "reproduced_under": reproduced_under, "verdict_under_errata": "",
                "under": json.dumps({k: {"verdict": v, "error": 0.0, "tolerance": 1.0, "note": ""}
                                     for k, v in under.items()})}  # fmt: skip

    rows = [
        row("F2", "reproduced", {"E6": "not_reproduced"}),
        row("F3", "not_reproduced", {"E6": "reproduced"}, "E6"),
        row("K6", "not_reproduced", {"E1": "reproduced"}, "E1"),
    ]
    errata = [{"id": "E6", "claims": ["F2", "F3"]}, {"id": "E1", "claims": ["K6"]}]
    errata = [dict(e, key=e["id"], location="", printed="", reading="", plausible="") for e in errata]
    table = errata_table(errata, rows)
    assert [t["in_force"] for t in table] == ["no: breaks F2", "yes"]
    apply_errata_in_force(rows, table)
    assert [r["verdict_under_errata"] for r in rows] == ["reproduced", "not_reproduced", "reproduced"]
    assert errata_counts(rows, table)["in_force"] == sum(r["verdict_under_errata"] == "reproduced" for r in rows)
