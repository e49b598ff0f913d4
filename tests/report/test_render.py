"""isolator.report.render: the whole report over a fake run (built by isolator.stages.report.run), the
remote-resource check, and the report of a real quick run (config/quick.yaml) in a scratch copy."""

from __future__ import annotations

import base64
import csv
import re
from collections import Counter

import nbformat
import pytest

from isolator.ledger import load_registry, read_ledger
from isolator.report.render import check_self_contained, external_resources
from isolator.report.sections import load_sections

from .conftest import REGISTRY, SECTIONS, fake_ledger, parse_html, write_report


def test_every_claim_id_once_in_ledger_table(report):
    ids = [c["id"] for c in load_registry(REGISTRY)["claims"]]
    row_ids = report["parsed"].row_ids
    assert sorted(row_ids) == sorted(f"claim-{i}" for i in ids)
    assert Counter(row_ids).most_common(1)[0][1] == 1
    all_ids = [a["id"] for _, a in report["parsed"].tags if "id" in a]
    assert len(all_ids) == len(set(all_ids)), "HTML element ids must be unique"


def test_every_internal_link_resolves(report):
    ids = {a["id"] for _, a in report["parsed"].tags if "id" in a}
    hrefs = [a["href"] for t, a in report["parsed"].tags if t == "a" and a.get("href", "").startswith("#")]
    assert hrefs and not [h for h in hrefs if h[1:] not in ids]
    # each row of the compact claims table links to the claim's evidence, inside the section that owns it
    main, appendix = report["html"].split('id="end-of-main-text"')
    for cid in (c["id"] for c in load_registry(REGISTRY)["claims"]):
        row = report["html"].split(f'id="claim-{cid}"')[1].split("</tr>")[0]
        assert f'href="#ev-{cid}"' in row, cid
        section = main.split(f'id="ev-{cid}"')[0].rsplit('<section class="stage" id="', 1)[1].split('"')[0]
        assert section.startswith("sec-"), cid
    # the raw tables and the notebooks come after the end of the main text, collapsed
    assert 'class="notebook raw"' in appendix and 'class="notebook' not in main
    assert 'class="data"' not in main and 'class="data"' in appendix


def test_methods_rendered_from_config(report):
    text = report["html"].split('id="methods"')[1].split('id="provenance"')[0]
    assert "Conventions" in text and "Solvers" in text and "Model derivation" in text
    cfg = report["config"]
    assert f"max_i |f_i(x_k)| &lt;= {cfg['fk']['tolerance']}" in text
    assert "q_d = P q_r / 2" in text
    assert "Configuration of this run" in text and "theta_sweep_deg" in text
    assert "{{" not in text and "{%" not in text


def test_no_remote_resources(report):
    text = report["html"]
    for tag, attrs in report["parsed"].tags:
        for key in ("src", "href", "srcset", "data", "poster", "xlink:href"):
            val = attrs.get(key, "").strip().lower()
            if tag == "a" and key == "href":
                continue
            assert not val.startswith(("http://", "https://", "//")), (tag, key, val)
    assert not any(t == "script" for t, _ in report["parsed"].tags)
    assert not any(t == "link" for t, _ in report["parsed"].tags)
    assert "@import" not in text and "mathjax" not in text.lower() and "require.js" not in text
    assert external_resources(text) == []


def test_claims_copy_is_identical(report):
    assert (report["dir"] / "results" / "report" / "claims.csv").read_bytes() == report["ledger"].read_bytes()


def test_check_self_contained():
    check_self_contained('<img src="data:image/png;base64,AAAA"><a href="https://doi.org/x">doi</a>')
    with pytest.raises(ValueError, match=r"remote resources \['//cdn.example.org/x.png'\]"):
        check_self_contained('<img alt="x" src="//cdn.example.org/x.png">')


def test_remote_resource_in_notebook_output_is_refused(tmp_path):
    nb = nbformat.v4.new_notebook()
    nb.cells = [
        nbformat.v4.new_code_cell(
            "x",
            outputs=[
                nbformat.v4.new_output(
                    "display_data", data={"text/html": '<script src="https://cdn.example.org/x.js"></script>'}
                )
            ],
        )
    ]
    path = tmp_path / "bad.ipynb"
    nbformat.write(nb, path)
    ledger = fake_ledger(tmp_path)
    with pytest.raises(ValueError, match="remote resources"):
        write_report(tmp_path / "index.html", ledger, [path])
    assert not (tmp_path / "index.html").exists()
    assert external_resources('<a href="https://doi.org/x">doi</a>') == []
    assert external_resources("<style>@import url('https://fonts.example/x.css');</style>")


@pytest.mark.slow
def test_report_from_quick_run(quick_run):
    """The real pipeline on config/quick.yaml in a scratch directory: every claim id once, counts equal to
    the ledger's, every built figure embedded, no remote resource, a copy of the ledger beside it."""
    text = (quick_run / "results" / "report" / "index.html").read_text(encoding="utf-8")
    parsed = parse_html(text)
    ids = [c["id"] for c in load_registry(quick_run / "config" / "claims.yaml")["claims"]]
    assert sorted(parsed.row_ids) == sorted(f"claim-{i}" for i in ids)
    for i in ids:
        assert text.count(f'id="claim-{i}"') == 1
    rows = read_ledger(quick_run / "results" / "claims" / "claims.csv")
    expected = Counter(r["verdict"] for r in rows)
    assert parsed.counts == {v: expected.get(v, 0) for v in parsed.counts}
    assert (quick_run / "results" / "report" / "claims.csv").read_bytes() == (
        quick_run / "results" / "claims" / "claims.csv"
    ).read_bytes()
    assert external_resources(text) == []
    assert not re.search(
        r"""(src|href|srcset|data|poster)\s*=\s*["']?\s*(https?:)?//""", re.sub(r"<a\b[^>]*>", "", text), re.IGNORECASE
    )
    # the two verdicts: the errata table of the run, and the ledger's columns under the errata
    table = list(csv.DictReader(open(quick_run / "results" / "claims" / "errata.csv", encoding="utf-8")))
    assert table and all(f'id="erratum-{e["id"]}"' in text for e in table)
    assert all(r["verdict_under_errata"] in ("reproduced", r["verdict"]) for r in rows)
    for f in (f for s in load_sections(SECTIONS)["sections"] for f in s.get("figures") or []):
        png = quick_run / f["image"]
        if png.exists():
            b64 = base64.b64encode(png.read_bytes()).decode("ascii")
            assert text.count(b64) == 1, f["id"]
    # wall time per stage, from the benchmark files of this run
    prov = text.split('id="provenance"')[1]
    for b in ("stiffness", "fk_convergence", "fig06", "claims"):
        assert f"<td>{b}</td>" in prov


def test_summary_shows_errata_and_counts_under_them(tmp_path, fig06):
    """A fake errata table: the summary lists each erratum with what it rescues and breaks, and counts the
    claims reproduced under the errata in force beside the counts as printed."""
    import contextlib
    import csv as _csv

    from isolator.ledger import ERRATA_COLUMNS

    ledger = fake_ledger(tmp_path)
    errata = tmp_path / "errata.csv"
    with open(errata, "w", newline="", encoding="utf-8") as fh:
        w = _csv.DictWriter(fh, fieldnames=list(ERRATA_COLUMNS))
        w.writeheader()
        w.writerow({**dict.fromkeys(ERRATA_COLUMNS, "x"), "id": "E9", "reading": "sin <for> cos", "claims": "S1",
                    "rescues": "", "breaks": "", "unchanged": "S1", "in_force": "no: rescues none"})  # fmt: skip
    with contextlib.chdir(fig06["dir"]):
        write_report(tmp_path / "index.html", ledger, [], sections=SECTIONS, errata=errata)
    text = (tmp_path / "index.html").read_text(encoding="utf-8")
    summary = text.split('id="summary"')[1].split('id="ledger"')[0]
    assert 'id="erratum-E9"' in summary and "sin &lt;for&gt; cos" in summary and "no: rescues none" in summary
    assert 'data-under="in_force">1<' in summary  # only the one claim reproduced as printed
    assert summary.index("most important findings") < summary.index('id="errata"')
    bad = tmp_path / "bad.csv"
    bad.write_text("id,reading\nE1,x\n", encoding="utf-8")
    with pytest.raises(ValueError, match="missing columns"), contextlib.chdir(fig06["dir"]):
        write_report(tmp_path / "index.html", ledger, [], sections=SECTIONS, errata=bad)
