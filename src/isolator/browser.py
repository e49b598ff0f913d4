"""Open an HTML file in headless Chromium (through Playwright) and report what a reader's browser would see.

Playwright's Python package drives the system's Chromium (Debian's ``/usr/bin/chromium``, installed by
``make chromium``) through ``executable_path``: no browser is downloaded (never run ``playwright
install``). Used by ``tests/test_browser.py``, by the report's PDF rule and from the command line::

    .venv/bin/python -m isolator.browser results/report/index.html --tiles results/report/tiles

What :func:`inspect_page` checks:

- every ``<img>`` decodes (``naturalWidth > 0`` after ``img.decode()``);
- no request leaves the file: every request whose URL is not ``file:``/``data:``/``about:``/``blob:``
  is recorded and aborted (Playwright's routing), so nothing leaves the machine;
- console errors, uncaught exceptions and failed local requests;
- every ``<details>`` opens (``open`` set, its content then taller than its summary);
- every in-page link (``href="#..."``) names an element id of the page;
- the ledger rows (``table.ledger tr.claim-row``);
- the whole page, viewport by viewport: with every ``<details>`` open, one screenshot per viewport
  height from top to bottom (so Chromium's ~16 000 px capture limit of a full-page screenshot does not
  apply), each checked non-blank (:func:`tile_is_blank`).

:func:`print_pdf` prints a page to an A4 PDF (``page.pdf``) and counts its pages with ``pdfinfo``
(Debian's poppler-utils), whole and up to the end of the main text.
"""

from __future__ import annotations

import argparse
import io
import json
import math
import os
import re
import shutil
import subprocess
import sys
import tempfile
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

__all__ = [
    "LOCAL_SCHEMES",
    "CHROMIUM_ARGS",
    "PageReport",
    "find_chromium",
    "tile_is_blank",
    "inspect_page",
    "pdf_pages",
    "print_pdf",
    "main",
]

#: URL schemes that do not leave the machine.
LOCAL_SCHEMES = ("data:", "file:", "about:", "blob:", "chrome-error:")

#: Chromium flags of this machine (no GPU, no background connections to a closed network).
CHROMIUM_ARGS = (
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
)

_PROBE = r"""
async () => {
  const imgs = Array.from(document.images);
  const decoded = await Promise.all(imgs.map(i => i.decode().then(() => true, () => false)));
  const rows = Array.from(document.querySelectorAll("table.ledger tr.claim-row"));
  const links = Array.from(document.querySelectorAll("a[href]")).map(a => a.getAttribute("href"));
  const inPage = links.filter(h => h.startsWith("#"));
  const broken = inPage.filter(h => {
    const id = decodeURIComponent(h.slice(1));
    return !(id === "" || document.getElementById(id) || document.getElementsByName(id).length);
  });
  const el = document.documentElement;
  return {
    images: imgs.map((i, k) => ({src: (i.getAttribute("src") || "").slice(0, 40), alt: i.alt,
                                  naturalWidth: i.naturalWidth, naturalHeight: i.naturalHeight,
                                  decoded: decoded[k]})),
    ledger_row_ids: rows.map(r => r.id),
    in_page_links: inPage.length,
    broken_links: Array.from(new Set(broken)),
    other_links: links.filter(h => !h.startsWith("#")),
    title: document.title,
    width: Math.max(el.scrollWidth, document.body.scrollWidth),
    client_width: el.clientWidth,
  };
}
"""

_OPEN_DETAILS = r"""
() => {
  const all = Array.from(document.querySelectorAll("details"));
  all.forEach(d => { d.open = true; });
  const closed = [];
  all.forEach((d, k) => {
    const s = d.querySelector(":scope > summary");
    const sh = s ? s.getBoundingClientRect().height : 0;
    if (!d.open || d.getBoundingClientRect().height <= sh + 1) {
      closed.push((s ? s.textContent : "details #" + k).trim().slice(0, 80));
    }
  });
  const el = document.documentElement;
  return {count: all.length, closed: closed, height: Math.max(el.scrollHeight, document.body.scrollHeight)};
}
"""


@dataclass
class PageReport:
    """What :func:`inspect_page` saw.

    Attributes
    ----------
    images : list of dict
        Per ``<img>``: ``src`` (first 40 characters), ``alt``, ``naturalWidth``, ``naturalHeight``,
        ``decoded`` (``img.decode()`` resolved).
    ledger_row_ids : list of str
        ``id`` of every ``tr.claim-row`` of ``table.ledger``.
    console_errors : list of str
        Console messages of type error/assert, uncaught exceptions, failed local requests.
    requests : list of str
        URL of every request the page made (``data:`` URLs cut short).
    remote_requests : list of str
        Those whose scheme is not one of :data:`LOCAL_SCHEMES` (each was aborted).
    details, details_not_opening : int, list of str
        Number of ``<details>`` and the summaries of those that did not open.
    in_page_links, broken_links, other_links : int, list of str, list of str
        Links to ``#...`` (and the targets that do not exist), and links elsewhere (navigation only).
    width, height, client_width : int
        Document width, height with every ``<details>`` open, viewport width (CSS pixels).
    tiles : list of dict
        Per viewport tile: ``y`` (scroll offset), ``blank`` and ``path`` (if saved).
    """

    images: list[dict[str, Any]] = field(default_factory=list)
    ledger_row_ids: list[str] = field(default_factory=list)
    console_errors: list[str] = field(default_factory=list)
    requests: list[str] = field(default_factory=list)
    remote_requests: list[str] = field(default_factory=list)
    details: int = 0
    details_not_opening: list[str] = field(default_factory=list)
    in_page_links: int = 0
    broken_links: list[str] = field(default_factory=list)
    other_links: list[str] = field(default_factory=list)
    title: str = ""
    width: int = 0
    height: int = 0
    client_width: int = 0
    tiles: list[dict[str, Any]] = field(default_factory=list)


def find_chromium() -> str:
    """Path of a Chromium binary (``$CHROMIUM``, then ``chromium``, ``chromium-browser``, ``google-chrome``).

    Raises
    ------
    FileNotFoundError
        None is installed (``make chromium`` installs Debian's ``chromium``).
    """
    candidates = [os.environ.get("CHROMIUM", ""), "chromium", "chromium-browser", "google-chrome"]
    for c in candidates:
        if c and shutil.which(c):
            return str(shutil.which(c))
    raise FileNotFoundError("chromium not found: install it (make chromium) or set CHROMIUM=/path")


def tile_is_blank(png: bytes, min_fraction: float = 1e-3) -> bool:
    """True if fewer than ``min_fraction`` of the tile's pixels differ from its most common colour."""
    from PIL import Image

    with Image.open(io.BytesIO(png)) as im:
        grey = im.convert("L")
        hist = grey.histogram()
        n = grey.width * grey.height
    return n == 0 or (n - max(hist)) < min_fraction * n


@contextmanager
def _page(html: str | os.PathLike[str], chromium: str | None, width: int, height: int, timeout: float) -> Iterator[Any]:
    """A Playwright page with ``html`` loaded, remote requests aborted, and the events recorded in
    ``page.isolator_report`` (a :class:`PageReport`)."""
    from playwright.sync_api import sync_playwright

    path = Path(html).resolve()
    if not path.is_file():
        raise FileNotFoundError(f"{path} does not exist")
    report = PageReport()

    def on_route(route: Any) -> None:
        url = route.request.url
        if url.startswith(LOCAL_SCHEMES):
            route.continue_()
        else:
            report.remote_requests.append(url)
            route.abort("blockedbyclient")

    def on_console(msg: Any) -> None:
        if msg.type in ("error", "assert"):
            report.console_errors.append(f"console.{msg.type}: {msg.text}")

    def on_failed(req: Any) -> None:
        if req.url.startswith(("file:", "blob:")):
            report.console_errors.append(f"request failed: {req.url} ({req.failure})")

    with tempfile.TemporaryDirectory(prefix="isolator-chromium-") as profile, sync_playwright() as pw:
        ctx = pw.chromium.launch_persistent_context(
            profile,
            executable_path=chromium or find_chromium(),
            headless=True,
            args=list(CHROMIUM_ARGS),
            viewport={"width": width, "height": height},
            timeout=timeout * 1000,
        )
        try:
            ctx.set_default_timeout(timeout * 1000)
            ctx.route("**/*", on_route)
            page = ctx.new_page()
            page.on("console", on_console)
            page.on("pageerror", lambda exc: report.console_errors.append(f"exception: {exc}"))
            page.on("requestfailed", on_failed)
            page.on("request", lambda r: report.requests.append(r.url[:60] if r.url.startswith("data:") else r.url))
            page.goto(path.as_uri(), wait_until="load")
            page.isolator_report = report
            yield page
        finally:
            ctx.close()


def inspect_page(
    html: str | os.PathLike[str],
    tiles_dir: str | os.PathLike[str] | None = None,
    chromium: str | None = None,
    width: int = 1300,
    height: int = 900,
    timeout: float = 120.0,
) -> PageReport:
    """Open ``html`` in headless Chromium and check it (module docstring); see :class:`PageReport`.

    Parameters
    ----------
    html : path
        The page (opened as a ``file:`` URL).
    tiles_dir : path, optional
        Where the viewport tiles are saved as ``tile_NNN.png`` (they are checked either way).
    chromium : str, optional
        Browser binary (default :func:`find_chromium`).
    width, height : int
        Viewport, CSS pixels (one tile is one viewport).
    timeout : float
        Seconds for the browser to start and for each page operation.
    """
    with _page(html, chromium, width, height, timeout) as page:
        report: PageReport = page.isolator_report
        probe = page.evaluate(_PROBE)
        for k in ("images", "ledger_row_ids", "in_page_links", "broken_links", "other_links", "title",
                  "width", "client_width"):  # fmt: skip
            setattr(report, k, probe[k])
        opened = page.evaluate(_OPEN_DETAILS)
        report.details, report.details_not_opening, report.height = opened["count"], opened["closed"], opened["height"]
        out = None if tiles_dir is None else Path(tiles_dir)
        if out is not None:
            out.mkdir(parents=True, exist_ok=True)
        for k in range(max(1, math.ceil(report.height / height))):
            y = k * height
            page.evaluate(f"window.scrollTo(0, {y})")
            png = page.screenshot(full_page=False)
            tile: dict[str, Any] = {"y": y, "blank": tile_is_blank(png)}
            if out is not None:
                tile["path"] = str(out / f"tile_{k:03d}.png")
                Path(tile["path"]).write_bytes(png)
            report.tiles.append(tile)
        page.wait_for_timeout(200)  # late console messages
    return report


def pdf_pages(pdf: str | os.PathLike[str]) -> int:
    """Number of pages of a PDF, read by ``pdfinfo`` (Debian's poppler-utils)."""
    exe = shutil.which("pdfinfo")
    if exe is None:
        raise FileNotFoundError("pdfinfo not found: install poppler-utils (make chromium)")
    out = subprocess.run([exe, str(pdf)], check=True, capture_output=True, text=True).stdout
    m = re.search(r"^Pages:\s+(\d+)", out, re.MULTILINE)
    if m is None:
        raise ValueError(f"pdfinfo printed no page count for {pdf}")
    return int(m.group(1))


def print_pdf(
    html: str | os.PathLike[str],
    pdf: str | os.PathLike[str],
    hide_after_main: Sequence[str] = ("#appendix",),
    chromium: str | None = None,
    timeout: float = 120.0,
) -> dict[str, int]:
    """Print ``html`` to an A4 PDF (headless Chromium, ``page.pdf``) and count its pages with ``pdfinfo``.

    The whole page is written to ``pdf``; the main text is measured by printing the page again with the
    elements of ``hide_after_main`` (CSS selectors: what follows the end of the main text) hidden.

    Returns
    -------
    dict
        ``pages`` (the whole PDF) and ``main_pages`` (the main text alone).
    """
    pdf = Path(pdf)
    pdf.parent.mkdir(parents=True, exist_ok=True)
    opts = {"format": "A4", "print_background": True, "margin": {k: "12mm" for k in ("top", "bottom", "left", "right")}}
    with _page(html, chromium, 1300, 900, timeout) as page:
        page.emulate_media(media="print")
        page.pdf(path=str(pdf), **opts)
        missing = [s for s in hide_after_main if page.query_selector(s) is None]
        if missing:
            raise ValueError(f"{html}: no element {missing} marks what follows the main text")
        page.add_style_tag(content=", ".join(hide_after_main) + " { display: none !important; }")
        with tempfile.TemporaryDirectory() as tmp:
            main = Path(tmp) / "main.pdf"
            page.pdf(path=str(main), **opts)
            main_pages = pdf_pages(main)
        report: PageReport = page.isolator_report
        if report.remote_requests:
            raise ValueError(f"{html} requested remote resources {report.remote_requests[:5]}")
    return {"pages": pdf_pages(pdf), "main_pages": main_pages}


def main(argv: list[str] | None = None) -> int:
    """Command line: inspect a page (print a JSON summary, exit 1 if a check fails), or print it to PDF."""
    ap = argparse.ArgumentParser(prog="python -m isolator.browser", description=__doc__.split("\n\n")[0])
    ap.add_argument("html", help="HTML file to open")
    ap.add_argument("--tiles", help="save the viewport tiles in this folder")
    ap.add_argument("--pdf", help="print to this A4 PDF instead and report the page counts")
    ap.add_argument("--width", type=int, default=1300)
    args = ap.parse_args(argv)
    if args.pdf:
        print(json.dumps(print_pdf(args.html, args.pdf)))
        return 0
    r = inspect_page(args.html, tiles_dir=args.tiles, width=args.width)
    bad_images = [i for i in r.images if not (i["decoded"] and i["naturalWidth"] > 0)]
    blank = [t["y"] for t in r.tiles if t["blank"]]
    summary = {
        "images": len(r.images),
        "images_not_decoded": bad_images,
        "ledger_rows": len(r.ledger_row_ids),
        "console_errors": r.console_errors,
        "remote_requests": r.remote_requests,
        "details": r.details,
        "details_not_opening": r.details_not_opening,
        "in_page_links": r.in_page_links,
        "broken_links": r.broken_links,
        "size": [r.width, r.height],
        "tiles": len(r.tiles),
        "blank_tiles_at_y": blank,
    }
    print(json.dumps(summary, indent=1))
    failed = bad_images or r.console_errors or r.remote_requests or r.details_not_opening or r.broken_links or blank
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
