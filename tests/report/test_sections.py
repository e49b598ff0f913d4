"""isolator.report.sections: the sections file checked and turned into stage/figure sections."""

from __future__ import annotations

import base64
import re
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from isolator.ledger import load_registry
from isolator.report.sections import claim_anchors, file_block, load_sections, section_files

from .conftest import REGISTRY, SECTIONS, esc


def test_sections_cover_every_claim_once_and_bad_metadata_is_refused(tmp_path):
    registry = load_registry(REGISTRY)
    meta = load_sections(SECTIONS, registry)
    owned = [c for s in meta["sections"] for c in s["claims"]]
    assert sorted(owned) == sorted(c["id"] for c in registry["claims"])
    twice = yaml.safe_load(SECTIONS.read_text(encoding="utf-8"))
    twice["sections"][1]["claims"].append(twice["sections"][0]["claims"][0])
    bad = tmp_path / "twice.yaml"
    bad.write_text(yaml.safe_dump(twice), encoding="utf-8")
    with pytest.raises(ValueError, match="is in sections"):
        load_sections(bad, registry)
    missing = yaml.safe_load(SECTIONS.read_text(encoding="utf-8"))
    missing["sections"][0]["claims"].pop()
    missing["sections"][0]["figures"][0]["claims"] = ["S1"]
    bad.write_text(yaml.safe_dump(missing), encoding="utf-8")
    with pytest.raises(ValueError, match="in no section"):
        load_sections(bad, registry)


def test_load_sections_refuses_missing_keys_and_stray_figure_claims(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("findings: []\n", encoding="utf-8")
    with pytest.raises(ValueError, match="non-empty list `sections`"):
        load_sections(bad)
    bad.write_text(yaml.safe_dump({"sections": [{"id": "a", "title": "A", "paper": "Sec. 1"}]}), encoding="utf-8")
    with pytest.raises(ValueError, match="lacks key 'claims'"):
        load_sections(bad)
    fig = {"id": "f", "number": 1, "caption": "c", "claims": ["K2"], "image": "x.png"}
    sec = {"id": "a", "title": "A", "paper": "Sec. 1", "claims": ["K1"], "figures": [fig]}
    bad.write_text(yaml.safe_dump({"sections": [sec]}), encoding="utf-8")
    with pytest.raises(ValueError, match=r"figure f names claims \['K2'\] not in section 'a'"):
        load_sections(bad)
    # a misspelt key is refused, naming it, at every level
    fig["claims"] = ["K1"]
    fig["tables"] = [{"path": "t.csv", "caption": "c", "colums": ["a"]}]
    bad.write_text(yaml.safe_dump({"sections": [sec]}), encoding="utf-8")
    with pytest.raises(ValueError, match="a table of figure 'f': unknown key 'colums'"):
        load_sections(bad)
    del fig["tables"]
    bad.write_text(yaml.safe_dump({"sections": [sec], "finding": []}), encoding="utf-8")
    with pytest.raises(ValueError, match="unknown key 'finding'"):
        load_sections(bad)
    sec["figure"] = []
    bad.write_text(yaml.safe_dump({"sections": [sec]}), encoding="utf-8")
    with pytest.raises(ValueError, match="section 'a': unknown key 'figure'"):
        load_sections(bad)
    del sec["figure"]
    bad.write_text(yaml.safe_dump({"sections": [sec]}), encoding="utf-8")
    assert load_sections(bad)["sections"][0]["figures"][0]["id"] == "f"


def test_section_files_lists_every_figure_and_table_once():
    meta = yaml.safe_load(SECTIONS.read_text(encoding="utf-8"))
    files = section_files(SECTIONS)
    assert files == sorted(set(files))
    for s in meta["sections"]:
        for t in s.get("tables") or []:
            assert t["path"] in files
        for f in s.get("figures") or []:
            assert f["image"] in files
            assert all(t["path"] in files for t in f.get("tables") or [])
    assert "results/figures/fig06.png" in files and "results/stiffness/sizing.csv" in files


def test_claim_anchors_point_at_the_first_figure_or_the_section():
    meta = load_sections(SECTIONS)
    anchors = claim_anchors(meta)
    for s in meta["sections"]:
        for c in s["claims"]:
            figs = [f for f in s.get("figures") or [] if c in f["claims"]]
            expected = f"fig-{figs[0]['id']}" if figs else f"sec-{s['id']}"
            assert anchors[c]["anchor"] == expected, c


def test_file_block_csv_filters_columns_and_rows(tmp_path):
    path = tmp_path / "t.csv"
    path.write_text("a,b,c\n1.23456789,x,<y>\n2,z,w\n3,x,v\n", encoding="utf-8")
    out = file_block(path, {"where": {"b": "x"}, "columns": ["a", "c"], "max_rows": 1})
    assert "<th>a</th><th>c</th>" in out and "<th>b</th>" not in out
    assert "<td>1.23457</td><td>&lt;y&gt;</td>" in out and "<td>2</td>" not in out
    assert "1 more rows in the file." in out
    with pytest.raises(ValueError, match="`where` names column 'q'"):
        file_block(path, {"where": {"q": 1}})
    with pytest.raises(ValueError, match=r"`columns` names \['q'\]"):
        file_block(path, {"columns": ["q"]})
    j = tmp_path / "t.json"
    j.write_text('{"k": [1, 2]}', encoding="utf-8")
    assert file_block(j) == '<pre class="file">{\n &quot;k&quot;: [\n  1,\n  2\n ]\n}</pre>'
    txt = tmp_path / "t.txt"
    txt.write_text("x" * 20, encoding="utf-8")
    assert file_block(txt, max_chars=5) == '<pre class="file">xxxxx\n… (15 more characters in the file)</pre>'


def test_figure_sections_show_paper_caption_claims_image_and_differences(report, fig06):
    text = report["html"]
    meta = load_sections(SECTIONS, load_registry(REGISTRY))
    figures = [f for s in meta["sections"] for f in s.get("figures") or []]
    assert {f["id"] for f in figures} >= {"fig06", "fig09", "fig10", "fig11", "fig12", "fig13"}
    for f in figures:
        block = text.split(f'id="fig-{f["id"]}"')[1].split("</article>")[0]
        if f["caption"]:
            assert f"&ldquo;{esc(f['caption'])}&rdquo;" in block or f"“{f['caption']}”" in block
        for cid in f["claims"]:
            assert f'href="#ev-{cid}"' in block
        assert "What differs:" in block
        if f["id"] == "fig06":  # built in this fake run: embedded byte for byte
            src = re.search(r'<img class="figure-image"[^>]*src="data:image/png;base64,([^"]+)"', block).group(1)
            assert base64.b64decode(src) == Path(fig06["out_png"]).read_bytes()
            # the numbers behind it are in the appendix, collapsed
            assert 'href="#tables-fig-fig06"' in block and "theta_balanced_deg" not in block
            behind = text.split('id="tables-fig-fig06"')[1].split("</div>")[0]
            assert "<details" in behind and "theta_balanced_deg" in behind
        else:  # not built here: a placeholder, never a stale file
            assert 'class="missing"' in block and "<img" not in block
    # fig06's supporting claim S1 is not_reproduced in the fake ledger: "what differs" names it and links to
    # its evidence, which its section shows once
    s1 = text.split('id="fig-fig06"')[1].split("</article>")[0].split("What differs:")[1]
    assert 'href="#ev-S1"' in s1 and "not reproduced" in s1
    assert esc("r_k2 = 1 gives 33.69 deg <fake>") in text.split('id="ev-S1"')[1].split("</div>")[0]


def test_import_is_light_for_the_workflow_parse():
    """workflow/rules/report.smk imports section_files when the workflow is parsed: no heavy package."""
    heavy = ("numpy", "sympy", "numba", "pandas", "yaml", "jinja2", "nbformat")
    code = f"import sys, isolator.report.sections; print(sorted(m for m in {heavy!r} if m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
