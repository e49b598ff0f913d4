"""The report in a real browser: headless Chromium (Debian's ``chromium``; ``make test`` installs it).

The report of the quick run (``quick_run`` fixture, config/quick.yaml in a scratch copy) is opened with
the network blocked through the DevTools protocol (:mod:`isolator.browser`): every image must decode,
the ledger must have one row per claim, the console must stay free of errors, and the page must make
no request that leaves the machine. A full-page screenshot is saved beside the report and copied to
``results/report/browser-screenshot.png`` of the project (generated, git-ignored). A small page with a
remote image, a broken image and a console error checks that the probe does see such faults.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from isolator.browser import find_chromium, inspect_page
from isolator.ledger import load_registry

ROOT = Path(__file__).resolve().parents[1]
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def chromium() -> str:
    try:
        return find_chromium()
    except FileNotFoundError as exc:  # a failure, not a skip: `make test` installs the package
        raise AssertionError(f"{exc}; `make test` (target `chromium`) installs Debian's chromium") from exc


@pytest.mark.slow
def test_report_in_headless_chromium(quick_run, chromium):
    html = quick_run / "results" / "report" / "index.html"
    shot = quick_run / "results" / "report" / "browser-screenshot.png"
    page = inspect_page(html, screenshot=shot, chromium=chromium)

    assert page.images, "the report shows no image"
    bad = [i for i in page.images if not (i["decoded"] and i["naturalWidth"] > 0 and i["naturalHeight"] > 0)]
    assert not bad, f"images that do not decode: {bad}"
    assert all(i["src"].startswith("data:image/") for i in page.images)

    ids = [c["id"] for c in load_registry(quick_run / "config" / "claims.yaml")["claims"]]
    assert sorted(page.ledger_row_ids) == sorted(f"claim-{i}" for i in ids)

    assert page.console_errors == []
    assert page.remote_requests == []
    assert page.requests and page.requests[0].startswith("file://")  # the probe saw the page load itself

    assert page.width <= page.client_width + 1, "the page scrolls sideways"
    png = shot.read_bytes()
    assert png.startswith(PNG_MAGIC)
    height = int.from_bytes(png[20:24], "big")
    assert height >= page.height - 1  # full page, not the viewport
    dest = ROOT / "results" / "report" / "browser-screenshot.png"
    dest.parent.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(shot, dest)


def test_probe_sees_remote_requests_broken_images_and_console_errors(tmp_path, chromium):
    page_path = tmp_path / "bad.html"
    page_path.write_text(
        "<!DOCTYPE html><html><head><title>bad</title></head><body>"
        '<img alt="remote" src="https://example.org/x.png">'
        '<img alt="broken" src="data:image/png;base64,AAAA">'
        '<table class="ledger"><tr class="claim-row" id="claim-A"><td>A</td></tr></table>'
        '<script>console.error("boom")</script></body></html>',
        encoding="utf-8",
    )
    page = inspect_page(page_path, chromium=chromium, timeout=30)
    assert any(u.startswith("https://example.org/") for u in page.remote_requests)
    assert {i["alt"] for i in page.images if i["naturalWidth"] == 0} == {"remote", "broken"}
    assert any("boom" in e for e in page.console_errors)
    assert page.ledger_row_ids == ["claim-A"]
