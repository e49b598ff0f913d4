"""Open an HTML file in headless Chromium and report what a reader's browser would see.

Dependency-free: Chromium is driven through the DevTools protocol over ``--remote-debugging-pipe``
(NUL-terminated JSON messages on file descriptors 3 and 4 of the browser process), so neither a
websocket library nor Playwright/Selenium is needed. Used by ``tests/test_browser.py`` and from the
command line::

    .venv/bin/python -m isolator.browser results/report/index.html --screenshot results/report/screenshot.png

What is checked (:func:`inspect_page`): every ``<img>`` decodes (``naturalWidth > 0`` after
``img.decode()``), the number of ledger rows (``tr.claim-row``), console errors and uncaught exceptions,
and every request the page made. Requests to the network are blocked (``Network.setBlockedURLs`` and a
host-resolver rule that resolves nothing), and still recorded, so a report that tries to fetch anything
is caught without anything leaving the machine. The screenshot is of the whole page (the viewport is
resized to the document's height first).
"""

from __future__ import annotations

import argparse
import base64
import json
import os
import select
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

__all__ = ["LOCAL_SCHEMES", "PageReport", "find_chromium", "inspect_page", "main"]

#: URL schemes that do not leave the machine.
LOCAL_SCHEMES = ("data:", "file:", "about:", "blob:", "chrome-error:")

_PROBE = r"""
(async () => {
  const imgs = Array.from(document.images);
  const decoded = await Promise.all(imgs.map(i => i.decode().then(() => true, () => false)));
  const rows = Array.from(document.querySelectorAll("table.ledger tr.claim-row"));
  const el = document.documentElement;
  return {
    images: imgs.map((i, k) => ({src: i.getAttribute("src").slice(0, 40), alt: i.alt,
                                  naturalWidth: i.naturalWidth, naturalHeight: i.naturalHeight,
                                  decoded: decoded[k]})),
    ledger_row_ids: rows.map(r => r.id),
    title: document.title,
    width: Math.max(el.scrollWidth, document.body.scrollWidth),
    height: Math.max(el.scrollHeight, document.body.scrollHeight),
    client_width: el.clientWidth,
  };
})()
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
        Console messages of level error/assert, uncaught exceptions, and browser log entries of level
        error.
    requests : list of str
        URL of every request the page made (``Network.requestWillBeSent``), ``data:`` URLs cut short.
    remote_requests : list of str
        Those whose scheme is not one of :data:`LOCAL_SCHEMES`.
    width, height, client_width : int
        Document size in CSS pixels and the viewport's width (``width > client_width``: the page
        scrolls sideways).
    screenshot : str or None
        Path of the full-page PNG, if one was asked for.
    """

    images: list[dict[str, Any]] = field(default_factory=list)
    ledger_row_ids: list[str] = field(default_factory=list)
    console_errors: list[str] = field(default_factory=list)
    requests: list[str] = field(default_factory=list)
    remote_requests: list[str] = field(default_factory=list)
    title: str = ""
    width: int = 0
    height: int = 0
    client_width: int = 0
    screenshot: str | None = None


def find_chromium() -> str:
    """Path of a Chromium binary (``$CHROMIUM``, then ``chromium``, ``chromium-browser``, ``google-chrome``).

    Raises
    ------
    FileNotFoundError
        None is installed (``make test`` installs Debian's ``chromium``).
    """
    candidates = [os.environ.get("CHROMIUM", ""), "chromium", "chromium-browser", "google-chrome"]
    for c in candidates:
        if c and shutil.which(c):
            return str(shutil.which(c))
    raise FileNotFoundError("chromium not found: install it (apt-get install chromium) or set CHROMIUM=/path")


class _Pipe:
    """The DevTools protocol over the browser's fds 3 (commands in) and 4 (messages out)."""

    def __init__(self, argv: list[str], stderr_path: Path, timeout: float) -> None:
        self.timeout = timeout
        cmd_r, self._cmd_w = os.pipe()
        self._msg_r, msg_w = os.pipe()

        def _child_fds() -> None:  # runs in the child between fork and exec
            # move both ends clear of 3 and 4 first (a pipe end may already be 3 or 4), then place them
            hi_r, hi_w = os.dup(cmd_r), os.dup(msg_w)
            if min(hi_r, hi_w) <= 4:
                hi_r, hi_w = os.dup2(hi_r, 100), os.dup2(hi_w, 101)
            os.dup2(hi_r, 3)
            os.dup2(hi_w, 4)
            os.set_inheritable(3, True)
            os.set_inheritable(4, True)

        self._stderr = open(stderr_path, "wb")  # noqa: SIM115  (closed in close())
        self.proc = subprocess.Popen(  # noqa: S603
            argv,
            stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL,
            stderr=self._stderr,
            preexec_fn=_child_fds,  # noqa: PLW1509
            close_fds=False,
        )
        os.close(cmd_r)
        os.close(msg_w)
        self._buf = b""
        self._next_id = 0
        self.events: list[dict[str, Any]] = []

    def _read_message(self, deadline: float) -> dict[str, Any]:
        while b"\0" not in self._buf:
            left = deadline - time.monotonic()
            if left <= 0:
                raise TimeoutError("chromium did not answer in time")
            ready, _, _ = select.select([self._msg_r], [], [], left)
            if ready:
                chunk = os.read(self._msg_r, 1 << 20)
                if not chunk:
                    raise RuntimeError(f"chromium exited (code {self.proc.poll()})")
                self._buf += chunk
        raw, self._buf = self._buf.split(b"\0", 1)
        return json.loads(raw)

    def call(self, method: str, params: dict[str, Any] | None = None, session: str | None = None) -> dict[str, Any]:
        self._next_id += 1
        msg: dict[str, Any] = {"id": self._next_id, "method": method, "params": params or {}}
        if session:
            msg["sessionId"] = session
        os.write(self._cmd_w, json.dumps(msg).encode() + b"\0")
        deadline = time.monotonic() + self.timeout
        while True:
            m = self._read_message(deadline)
            if m.get("id") == self._next_id:
                if "error" in m:
                    raise RuntimeError(f"{method}: {m['error']}")
                return m.get("result", {})
            self.events.append(m)

    def wait_event(self, method: str, deadline: float) -> dict[str, Any]:
        for m in self.events:
            if m.get("method") == method:
                return m
        while True:
            m = self._read_message(deadline)
            self.events.append(m)
            if m.get("method") == method:
                return m

    def drain(self, seconds: float) -> None:
        deadline = time.monotonic() + seconds
        try:
            while True:
                self.events.append(self._read_message(deadline))
        except TimeoutError:
            pass

    def close(self) -> None:
        try:
            os.write(self._cmd_w, json.dumps({"id": 0, "method": "Browser.close"}).encode() + b"\0")
            self.proc.wait(timeout=10)
        except (OSError, subprocess.TimeoutExpired):
            self.proc.kill()
            self.proc.wait()
        for fd in (self._cmd_w, self._msg_r):
            try:
                os.close(fd)
            except OSError:
                pass
        self._stderr.close()


def inspect_page(
    html_path: str | os.PathLike[str],
    screenshot: str | os.PathLike[str] | None = None,
    width: int = 1300,
    timeout: float = 60.0,
    chromium: str | None = None,
) -> PageReport:
    """Load ``html_path`` in headless Chromium with the network blocked and report what happened.

    Parameters
    ----------
    html_path : path
        The HTML file (opened as ``file://``).
    screenshot : path, optional
        Where to write a full-page PNG screenshot.
    width : int
        Viewport width in CSS pixels.
    timeout : float
        Seconds allowed for each protocol call and for the page load.
    chromium : str, optional
        Browser binary (default :func:`find_chromium`).

    Returns
    -------
    PageReport

    Raises
    ------
    FileNotFoundError
        ``html_path`` or the browser does not exist.
    TimeoutError, RuntimeError
        The browser did not load the page or answer in time, or exited.
    """
    path = Path(html_path).resolve()
    if not path.is_file():
        raise FileNotFoundError(f"html_path: no such file {path}")
    binary = chromium or find_chromium()
    with tempfile.TemporaryDirectory(prefix="isolator-chromium-") as profile:
        argv = [
            binary,
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-quic",
            "--no-first-run",
            "--no-default-browser-check",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--disable-extensions",
            "--disable-dev-shm-usage",
            "--host-resolver-rules=MAP * ~NOTFOUND",
            f"--user-data-dir={profile}",
            "--remote-debugging-pipe",
            "about:blank",
        ]
        cdp = _Pipe(argv, Path(profile) / "stderr.log", timeout)
        try:
            target = cdp.call("Target.createTarget", {"url": "about:blank"})["targetId"]
            session = cdp.call("Target.attachToTarget", {"targetId": target, "flatten": True})["sessionId"]
            for domain in ("Page", "Runtime", "Log", "Network"):
                cdp.call(f"{domain}.enable", session=session)
            cdp.call(
                "Network.setBlockedURLs",
                {"urls": ["http://*", "https://*", "ws://*", "wss://*", "ftp://*"]},
                session=session,
            )
            cdp.call(
                "Emulation.setDeviceMetricsOverride",
                {"width": width, "height": 1000, "deviceScaleFactor": 1, "mobile": False},
                session=session,
            )
            cdp.events.clear()
            cdp.call("Page.navigate", {"url": path.as_uri()}, session=session)
            cdp.wait_event("Page.loadEventFired", time.monotonic() + timeout)
            probe = cdp.call(
                "Runtime.evaluate",
                {"expression": _PROBE, "awaitPromise": True, "returnByValue": True},
                session=session,
            )
            if "exceptionDetails" in probe:
                raise RuntimeError(f"page probe failed: {probe['exceptionDetails']}")
            value = probe["result"]["value"]
            report = PageReport(
                images=value["images"],
                ledger_row_ids=value["ledger_row_ids"],
                title=value["title"],
                width=int(value["width"]),
                height=int(value["height"]),
                client_width=int(value["client_width"]),
            )
            if screenshot is not None:
                cdp.call(
                    "Emulation.setDeviceMetricsOverride",
                    {"width": width, "height": report.height, "deviceScaleFactor": 1, "mobile": False},
                    session=session,
                )
                shot = cdp.call(
                    "Page.captureScreenshot",
                    {"format": "png", "captureBeyondViewport": True, "fromSurface": True},
                    session=session,
                )
                out = Path(screenshot)
                out.parent.mkdir(parents=True, exist_ok=True)
                out.write_bytes(base64.b64decode(shot["data"]))
                report.screenshot = str(out)
            cdp.drain(0.3)  # late console messages
        finally:
            cdp.close()
    for m in cdp.events:
        method, params = m.get("method"), m.get("params", {})
        if method == "Network.requestWillBeSent":
            url = params["request"]["url"]
            report.requests.append(url[:60] if url.startswith("data:") else url)
            if not url.startswith(LOCAL_SCHEMES):
                report.remote_requests.append(url)
        elif method == "Runtime.consoleAPICalled" and params.get("type") in ("error", "assert"):
            text = " ".join(str(a.get("value", a.get("description", ""))) for a in params.get("args", []))
            report.console_errors.append(f"console.{params['type']}: {text}")
        elif method == "Runtime.exceptionThrown":
            d = params.get("exceptionDetails", {})
            report.console_errors.append(f"exception: {d.get('exception', {}).get('description', d.get('text'))}")
        elif method == "Log.entryAdded" and params.get("entry", {}).get("level") == "error":
            e = params["entry"]
            report.console_errors.append(f"log ({e.get('source')}): {e.get('text')} {e.get('url', '')}".strip())
    return report


def main(argv: list[str] | None = None) -> int:
    """Command line: inspect a report, print a JSON summary, exit 1 if a check fails."""
    ap = argparse.ArgumentParser(prog="python -m isolator.browser", description=__doc__.split("\n\n")[0])
    ap.add_argument("html", help="HTML file to open")
    ap.add_argument("--screenshot", help="write a full-page PNG here")
    ap.add_argument("--width", type=int, default=1300)
    args = ap.parse_args(argv)
    r = inspect_page(args.html, screenshot=args.screenshot, width=args.width)
    bad_images = [i for i in r.images if not (i["decoded"] and i["naturalWidth"] > 0)]
    summary = {
        "images": len(r.images),
        "images_not_decoded": bad_images,
        "ledger_rows": len(r.ledger_row_ids),
        "console_errors": r.console_errors,
        "remote_requests": r.remote_requests,
        "size": [r.width, r.height],
        "screenshot": r.screenshot,
    }
    print(json.dumps(summary, indent=1))
    return 1 if bad_images or r.console_errors or r.remote_requests else 0


if __name__ == "__main__":
    sys.exit(main())
