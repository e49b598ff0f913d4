"""isolator.stages.report: the report stage returns the report and the ledger copy, writing nothing."""

from __future__ import annotations

import contextlib
import logging
import re

import pytest
import yaml

from isolator.stages.report import run

from ..conftest import ROOT
from ..report.conftest import CONFIG, METHODS, REGISTRY, REPORT_TEMPLATE, SECTIONS, fake_ledger


def _run(d, ledger, notebooks, log=None):
    with contextlib.chdir(d):
        return run(
            template=REPORT_TEMPLATE,
            ledger=ledger,
            registry=REGISTRY,
            notebooks=notebooks,
            config_files=[CONFIG],
            sections=SECTIONS,
            methods=METHODS,
            run_config=yaml.safe_load(CONFIG.read_text(encoding="utf-8")),
            available=[],
            root=ROOT,
            log=log,
        )


def test_run_builds_report_and_ledger_copy(tmp_path, caplog):
    ledger = fake_ledger(tmp_path)
    before = sorted(tmp_path.rglob("*"))
    log = logging.getLogger("isolator.stages-test")
    caplog.set_level(logging.INFO, logger=log.name)
    out = _run(tmp_path, ledger, [], log=log)
    assert sorted(tmp_path.rglob("*")) == before  # writes nothing
    assert out["claims"].encode("utf-8") == ledger.read_bytes()
    assert out["counts"] == {"reproduced": 1, "not_reproduced": 2, "inconclusive": 1, "pending": 23}
    assert out["html"].count('class="claim-row"') == 27
    # nothing is available: every figure is a placeholder
    block = out["html"].split('id="fig-fig06"')[1].split("</article>")[0]
    assert 'class="missing"' in block and 'class="figure-image"' not in block
    assert re.search(r"verdict counts \{'reproduced': 1, 'not_reproduced': 2", caplog.text)
    assert "notebooks []" in caplog.text and "figures and tables shown []" in caplog.text


def test_run_refuses_a_stale_ledger(tmp_path):
    ledger = fake_ledger(tmp_path)
    header, first, *rest = ledger.read_text(encoding="utf-8").splitlines(keepends=True)
    ledger.write_text("".join([header, "ZZ9" + first[first.index(",") :], *rest]), encoding="utf-8")
    with pytest.raises(ValueError, match="ledger and registry disagree"):
        _run(tmp_path, ledger, [])


def test_pdf_counts_pages_against_the_limits(tmp_path):
    from isolator.stages.report import PAGE_LIMITS, pdf

    long = "".join(f"<p style='break-before: page'>page {k}</p>" for k in range(PAGE_LIMITS["main_pages"] + 1))
    html = tmp_path / "r.html"
    html.write_text(f"<!DOCTYPE html><html><body>{long}<section id='appendix'>a</section></body></html>", "utf-8")
    out = pdf(html, tmp_path / "r.pdf")
    # 13 forced pages of main text (one more than allowed), then the appendix on the last page
    assert out == {"pages": 13, "main_pages": 13, "limits": PAGE_LIMITS, "within_limits": False}
    assert (tmp_path / "r.pdf").read_bytes().startswith(b"%PDF")
