"""isolator.stages.claims: the ledger stage merges the stages' verdicts files with the registry."""

from __future__ import annotations

import pytest

from isolator.ledger import Verdict, load_registry, write_verdicts
from isolator.stages.claims import run

from ..conftest import ROOT

REGISTRY = ROOT / "config" / "claims.yaml"


def test_run_merges_verdicts_and_counts(tmp_path):
    ids = [c["id"] for c in load_registry(REGISTRY)["claims"]]
    a, b = tmp_path / "a.json", tmp_path / "b.json"
    write_verdicts(a, [Verdict(ids[0], 1.0, "reproduced", "evidence a", abs_error=0.0, tolerance=0.5)])
    write_verdicts(b, [Verdict(ids[1], 2.0, "not_reproduced", "evidence b")])
    out = run(REGISTRY, [a, b])
    assert [r["id"] for r in out["rows"]] == ids
    assert out["rows"][0]["verdict"] == "reproduced" and out["rows"][0]["tolerance"] == "0.5"
    assert out["rows"][1]["evidence"] == "evidence b"
    assert out["counts"] == {"reproduced": 1, "not_reproduced": 1, "inconclusive": 0, "pending": len(ids) - 2}


def test_run_refuses_missing_inputs_before_reading(tmp_path):
    with pytest.raises(ValueError, match=r"input files \[.*absent.json'\] do not exist"):
        run(REGISTRY, [tmp_path / "absent.json"])
