"""The report in a real browser: Playwright driving the system's headless Chromium (Debian's ``chromium``,
installed by ``make chromium``; Playwright's own browser download is never used).

The report of the quick run (``quick_run`` fixture, config/quick.yaml in a scratch copy) is opened with every
request that would leave the file aborted (:mod:`isolator.browser`): every image must decode, no request may
leave the file, the console must stay free of errors, every ``<details>`` must open, every in-page link must
resolve, the ledger must have one row per claim, and the whole page (every ``<details>`` open) is screenshotted
viewport by viewport, each tile non-blank. The quick run's printed report (rule ``report_pdf``) must keep
the page limits: the main text at most 12 A4 pages, the whole at most 20. A small page with a remote image, a
broken image, a console error, a broken link and a blank stretch checks that the probe sees such faults.
"""

from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path

import pytest

from isolator.browser import find_chromium, inspect_page, pdf_pages, print_pdf, tile_is_blank
from isolator.ledger import load_registry
from isolator.stages.report import PAGE_LIMITS

ROOT = Path(__file__).resolve().parents[1]
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
VIEWPORT = (1300, 900)


@pytest.fixture(scope="module")
def chromium() -> str:
    try:
        return find_chromium()
    except FileNotFoundError as exc:  # a failure, not a skip: `make test` installs the package
        raise AssertionError(f"{exc}; `make test` (target `chromium`) installs Debian's chromium") from exc


@pytest.mark.slow
def test_report_in_headless_chromium(quick_run, chromium, tmp_path):
    html = quick_run / "results" / "report" / "index.html"
    page = inspect_page(html, tiles_dir=tmp_path / "tiles", chromium=chromium, width=VIEWPORT[0], height=VIEWPORT[1])

    assert page.images, "the report shows no image"
    bad = [i for i in page.images if not (i["decoded"] and i["naturalWidth"] > 0 and i["naturalHeight"] > 0)]
    assert not bad, f"images that do not decode: {bad}"
    assert all(i["src"].startswith("data:image/") for i in page.images)

    ids = [c["id"] for c in load_registry(quick_run / "config" / "claims.yaml")["claims"]]
    assert sorted(page.ledger_row_ids) == sorted(f"claim-{i}" for i in ids)

    assert page.console_errors == []
    assert page.remote_requests == []
    assert page.requests and page.requests[0].startswith("file://")  # the probe saw the page load itself

    assert page.details > 10 and page.details_not_opening == []
    assert page.in_page_links > len(ids) and page.broken_links == []

    assert page.width <= page.client_width + 1, "the page scrolls sideways"
    # the whole page, viewport by viewport, each tile non-blank (beyond Chromium's ~16 000 px capture limit)
    assert len(page.tiles) * VIEWPORT[1] >= page.height > 16_000
    assert [t["y"] for t in page.tiles] == [k * VIEWPORT[1] for k in range(len(page.tiles))]
    blank = [t["y"] for t in page.tiles if t["blank"]]
    assert not blank, f"blank tiles at y = {blank}"
    first = Path(page.tiles[0]["path"]).read_bytes()
    assert first.startswith(PNG_MAGIC) and int.from_bytes(first[16:20], "big") == VIEWPORT[0]
    dest = ROOT / "results" / "report" / "browser-screenshot.png"  # the first screen, for a person to look at
    dest.parent.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(page.tiles[0]["path"], dest)


@pytest.mark.slow
def test_printed_report_keeps_its_page_limits(quick_run):
    report = quick_run / "results" / "report"
    pages = json.loads((report / "report_pages.json").read_text(encoding="utf-8"))
    assert pages["limits"] == PAGE_LIMITS == {"main_pages": 12, "pages": 20}
    # counted again, independently of the rule, by pdfinfo on the PDF the rule wrote
    assert pdf_pages(report / "report.pdf") == pages["pages"]
    assert 1 <= pages["main_pages"] <= 12, pages
    assert pages["main_pages"] < pages["pages"] <= 20, pages
    assert pages["within_limits"] is True
    out = subprocess.run(["pdfinfo", str(report / "report.pdf")], capture_output=True, text=True, check=True).stdout
    assert "pts (A4)" in out


def test_probe_sees_remote_requests_broken_images_console_errors_and_links(tmp_path, chromium):
    page_path = tmp_path / "bad.html"
    page_path.write_text(
        "<!DOCTYPE html><html><head><title>bad</title></head><body>"
        '<img alt="remote" src="https://example.org/x.png">'
        '<img alt="broken" src="data:image/png;base64,AAAA">'
        '<a href="#nowhere">broken link</a> <a href="#claim-A">good link</a>'
        "<details><summary>more</summary><p>hidden text</p></details>"
        '<table class="ledger"><tr class="claim-row" id="claim-A"><td>A</td></tr></table>'
        '<div style="height: 3000px"></div>'
        '<script>console.error("boom")</script></body></html>',
        encoding="utf-8",
    )
    page = inspect_page(page_path, chromium=chromium, timeout=30, width=800, height=600)
    assert any(u.startswith("https://example.org/") for u in page.remote_requests)
    assert {i["alt"] for i in page.images if i["naturalWidth"] == 0} == {"remote", "broken"}
    assert any("boom" in e for e in page.console_errors)
    assert page.ledger_row_ids == ["claim-A"]
    assert page.broken_links == ["#nowhere"] and page.in_page_links == 2
    assert page.details == 1 and page.details_not_opening == []
    # the empty 3000 px below the content: the first tile has content, the later ones are blank
    assert len(page.tiles) >= 5 and not page.tiles[0]["blank"] and page.tiles[-1]["blank"]


def test_blank_tile_and_pdf_page_count(tmp_path, chromium):
    from PIL import Image

    buf = tmp_path / "white.png"
    Image.new("RGB", (200, 100), "white").save(buf)
    assert tile_is_blank(buf.read_bytes())
    im = Image.new("RGB", (200, 100), "white")
    im.paste((0, 0, 0), (10, 10, 40, 20))  # 300 of 20 000 pixels: 1.5 %
    im.save(buf)
    assert not tile_is_blank(buf.read_bytes())
    # three forced A4 pages, the appendix on the last: 2 main pages, 3 in all
    html = tmp_path / "pages.html"
    html.write_text(
        "<!DOCTYPE html><html><body><p>one</p><p style='break-before: page'>two</p>"
        "<section id='appendix' style='break-before: page'>three</section></body></html>",
        encoding="utf-8",
    )
    assert print_pdf(html, tmp_path / "p.pdf", chromium=chromium, timeout=30) == {"pages": 3, "main_pages": 2}
    with pytest.raises(ValueError, match="marks what follows the main text"):
        print_pdf(html, tmp_path / "q.pdf", hide_after_main=("#absent",), chromium=chromium, timeout=30)
