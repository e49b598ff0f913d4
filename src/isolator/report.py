"""The reproduction report: one self-contained, offline HTML file.

The report has four parts, in this order: a summary (verdict counts and the claims that were not
reproduced or are inconclusive, with their evidence), the claims ledger (one row per claim, anchored
``#claim-<id>``), one section per executed notebook (its outputs; code hidden where the cell is tagged
:data:`HIDE_INPUT_TAGS`), and a provenance block (git commit, Python and package versions, run date,
config files with their sha256).

Everything is embedded: images as ``data:`` URIs, CSS inline, no scripts, no web fonts, no MathJax;
LaTeX in markdown cells is left as text. :func:`external_resources` lists any ``src``/``href`` that
would load something from the network, and :func:`write_report` refuses to write a report that has one.
"""

from __future__ import annotations

import base64
import csv
import hashlib
import html
import json
import os
import platform
import re
import subprocess
import sys
from collections.abc import Mapping, Sequence
from datetime import UTC, datetime
from importlib import metadata
from pathlib import Path
from typing import Any

from .claims import LEDGER_COLUMNS, VERDICTS, atomic_write_text, load_registry

__all__ = [
    "HIDE_INPUT_TAGS",
    "REMOVE_CELL_TAGS",
    "PROVENANCE_PACKAGES",
    "read_ledger",
    "verdict_counts",
    "ledger_table_rows",
    "findings",
    "render_output",
    "notebook_section",
    "provenance",
    "external_resources",
    "render_report",
    "write_report",
]

#: Code cells with one of these tags show their outputs but not their source.
HIDE_INPUT_TAGS = frozenset({"hide-input", "remove-input"})
#: Cells with one of these tags are left out entirely (papermill's parameter cells carry no output).
REMOVE_CELL_TAGS = frozenset({"remove-cell", "parameters", "injected-parameters"})
#: Packages whose versions the provenance block lists.
PROVENANCE_PACKAGES = (
    "isolator",
    "numpy",
    "scipy",
    "sympy",
    "numba",
    "snakemake",
    "pandas",
    "matplotlib",
    "papermill",
    "nbformat",
    "jinja2",
)

# Output MIME types in order of preference (first present wins).
_MIME_ORDER = (
    "image/svg+xml",
    "image/png",
    "image/jpeg",
    "text/html",
    "text/markdown",
    "text/latex",
    "text/plain",
)
_ANSI = re.compile(r"\x1b\[[0-9;]*[A-Za-z]")
# An attribute that makes the browser fetch something: src / href / srcset / data / poster /
# xlink:href, and CSS url(...) / @import.
_RESOURCE_ATTR = re.compile(
    r"""<(?P<tag>[a-zA-Z][\w:-]*)\b[^>]*?\s(?P<attr>src|srcset|href|xlink:href|data|poster)\s*=\s*"""
    r"""(?P<q>["']?)(?P<url>[^"'\s>]+)""",
    re.IGNORECASE,
)
_CSS_URL = re.compile(r"""(?:url\(\s*["']?|@import\s+["'])(?P<url>[^"')\s]+)""", re.IGNORECASE)
_REMOTE = re.compile(r"^\s*(?:https?:)?//", re.IGNORECASE)


# --------------------------------------------------------------------------------------------------
# ledger


def read_ledger(path: str | os.PathLike[str]) -> list[dict[str, str]]:
    """Read ``results/claims/claims.csv`` (columns :data:`isolator.claims.LEDGER_COLUMNS`).

    Raises
    ------
    ValueError
        A column is missing, an id repeats, or a verdict is not one of :data:`isolator.claims.VERDICTS`.
    """
    with open(path, encoding="utf-8", newline="") as fh:
        reader = csv.DictReader(fh)
        missing = [c for c in LEDGER_COLUMNS if c not in (reader.fieldnames or [])]
        if missing:
            raise ValueError(f"ledger {path}: missing columns {missing}")
        rows = [dict(r) for r in reader]
    seen: set[str] = set()
    for r in rows:
        if r["id"] in seen:
            raise ValueError(f"ledger {path}: claim id {r['id']!r} appears twice")
        seen.add(r["id"])
        if r["verdict"] not in VERDICTS:
            raise ValueError(f"ledger {path}: claim {r['id']} has verdict {r['verdict']!r}, not one of {VERDICTS}")
    return rows


def verdict_counts(rows: Sequence[Mapping[str, Any]]) -> dict[str, int]:
    """Number of ledger rows per verdict, for every verdict of :data:`isolator.claims.VERDICTS`."""
    counts = dict.fromkeys(VERDICTS, 0)
    for r in rows:
        if r["verdict"] not in counts:
            raise ValueError(f"claim {r['id']}: unknown verdict {r['verdict']!r}")
        counts[r["verdict"]] += 1
    return counts


def _format_value(text: str) -> str:
    """A ledger JSON cell as compact readable text (``key = value`` lines for a mapping)."""
    if text is None or text == "":
        return "—"
    try:
        value = json.loads(text)
    except (TypeError, ValueError):
        return str(text)
    if isinstance(value, Mapping):
        return "\n".join(f"{k} = {_compact(v)}" for k, v in value.items())
    return _compact(value)


def _compact(value: Any) -> str:
    if isinstance(value, str):
        return value
    if isinstance(value, float):
        return f"{value:.7g}"
    if isinstance(value, list):
        return "[" + ", ".join(_compact(v) for v in value) + "]"
    if isinstance(value, Mapping):
        return "{" + ", ".join(f"{k}: {_compact(v)}" for k, v in value.items()) + "}"
    return json.dumps(value)


def _format_number(text: str) -> str:
    if text is None or text == "":
        return "—"
    try:
        return f"{float(text):.3g}"
    except ValueError:
        return str(text)


def ledger_table_rows(rows: Sequence[Mapping[str, str]], registry: Mapping[str, Any]) -> list[dict[str, str]]:
    """Ledger rows joined with the registry's ``where``, values formatted for display.

    Raises
    ------
    ValueError
        The ledger and the registry do not hold the same claim ids (a stale ledger).
    """
    where = {c["id"]: " ".join(str(c.get("where", "")).split()) for c in registry["claims"]}
    ids = [r["id"] for r in rows]
    unknown = sorted(set(ids) - set(where))
    absent = sorted(set(where) - set(ids))
    if unknown or absent:
        raise ValueError(
            f"ledger and registry disagree: ids not in the registry {unknown}, registry ids not in the ledger {absent}"
        )
    return [
        {
            "id": r["id"],
            "where": where[r["id"]],
            "statement": r["quantity"],
            "paper_value": _format_value(r["paper_value"]),
            "reproduced_value": _format_value(r["reproduced_value"]),
            "abs_error": _format_number(r["abs_error"]),
            "tolerance": _format_number(r["tolerance"]),
            "verdict": r["verdict"],
            "evidence": r["evidence"],
        }
        for r in rows
    ]


def findings(table_rows: Sequence[Mapping[str, str]]) -> list[dict[str, str]]:
    """The summary's findings: every ``not_reproduced`` claim, then every ``inconclusive`` one."""
    order = ("not_reproduced", "inconclusive")
    return [dict(r) for v in order for r in table_rows if r["verdict"] == v]


# --------------------------------------------------------------------------------------------------
# notebooks


def _text(value: Any) -> str:
    return "".join(value) if isinstance(value, list) else str(value)


def _data_uri(mime: str, data: Any) -> str:
    if mime == "image/svg+xml":
        payload = base64.b64encode(_text(data).encode("utf-8")).decode("ascii")
    else:  # nbformat stores binary images base64-encoded already
        payload = re.sub(r"\s+", "", _text(data))
    return f"data:{mime};base64,{payload}"


def render_output(output: Mapping[str, Any]) -> str:
    """HTML of one notebook output (nbformat v4); images become ``data:`` URIs."""
    kind = output.get("output_type")
    if kind == "stream":
        name = output.get("name", "stdout")
        return f'<pre class="stream {html.escape(name)}">{html.escape(_text(output.get("text", "")))}</pre>'
    if kind == "error":
        tb = _ANSI.sub("", "\n".join(output.get("traceback", [])))
        head = f"{output.get('ename', 'Error')}: {output.get('evalue', '')}"
        return f'<pre class="error">{html.escape(head)}\n{html.escape(tb)}</pre>'
    if kind in ("display_data", "execute_result"):
        data = output.get("data", {})
        for mime in _MIME_ORDER:
            if mime not in data:
                continue
            if mime.startswith("image/"):
                alt = _text(data.get("text/plain", "figure"))
                alt = "figure" if re.fullmatch(r"<.* object( at 0x[0-9a-f]+)?>", alt.strip()) else alt
                alt = html.escape(alt)
                return f'<img class="output-image" alt="{alt}" src="{_data_uri(mime, data[mime])}">'
            if mime == "text/html":
                return f'<div class="output-html">{_text(data[mime])}</div>'
            if mime == "text/markdown":
                return f'<div class="output-markdown">{_markdown(_text(data[mime]))}</div>'
            return f'<pre class="output-text">{html.escape(_text(data[mime]))}</pre>'
        return ""
    return ""


def _markdown(text: str) -> str:
    from nbconvert.filters.markdown_mistune import markdown2html_mistune

    return markdown2html_mistune(text)


def _tags(cell: Mapping[str, Any]) -> set[str]:
    return set(cell.get("metadata", {}).get("tags", []))


def notebook_section(path: str | os.PathLike[str]) -> dict[str, str]:
    """Title, anchor and body HTML of one executed notebook.

    Markdown cells are rendered (math left as LaTeX text); code cells show their outputs, and their
    source unless tagged with one of :data:`HIDE_INPUT_TAGS`; cells tagged with one of
    :data:`REMOVE_CELL_TAGS` are dropped.
    """
    import nbformat

    nb = nbformat.read(path, as_version=4)
    stem = Path(path).stem
    title = stem
    parts: list[str] = []
    for cell in nb.cells:
        tags = _tags(cell)
        if tags & REMOVE_CELL_TAGS:
            continue
        if cell.cell_type == "markdown":
            src = _text(cell.source)
            if title == stem:
                m = re.match(r"\s*#\s+(.+)", src)
                if m:
                    title = m.group(1).strip()
                    src = src[m.end() :]
            parts.append(f'<div class="cell markdown">{_markdown(src)}</div>')
        elif cell.cell_type == "code":
            body = []
            if not tags & HIDE_INPUT_TAGS and cell.source.strip():
                body.append(f'<pre class="input"><code>{html.escape(_text(cell.source))}</code></pre>')
            body += [render_output(o) for o in cell.get("outputs", [])]
            body = [b for b in body if b]
            if body:
                parts.append('<div class="cell code">' + "\n".join(body) + "</div>")
    anchor = "nb-" + re.sub(r"[^A-Za-z0-9_-]+", "-", stem)
    return {"title": title, "anchor": anchor, "path": str(path), "html": "\n".join(parts)}


# --------------------------------------------------------------------------------------------------
# provenance


def _sha256(path: str | os.PathLike[str]) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def _git(root: Path, *args: str) -> str | None:
    try:
        out = subprocess.run(["git", "-C", str(root), *args], capture_output=True, text=True, timeout=20, check=True)
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout.strip()


def _run_date() -> str:
    epoch = os.environ.get("SOURCE_DATE_EPOCH")
    when = datetime.fromtimestamp(int(epoch), UTC) if epoch else datetime.now(UTC)
    return when.replace(microsecond=0).isoformat()


def provenance(
    config_files: Sequence[str | os.PathLike[str]],
    root: str | os.PathLike[str] = ".",
    extra_files: Sequence[str | os.PathLike[str]] = (),
) -> dict[str, Any]:
    """What produced the report: git commit and dirty flag, Python and package versions, date, configs.

    Parameters
    ----------
    config_files : sequence of path
        Config files of the run; each is listed with its sha256.
    root : path
        Repository root, for ``git``.
    extra_files : sequence of path
        Further inputs to list with their sha256 (e.g. the claims registry).

    Returns
    -------
    dict
        ``git_commit`` (or a reason it is unavailable), ``git_dirty`` (bool or None), ``python``,
        ``platform``, ``packages`` (name -> version), ``run_date`` (UTC, ISO 8601; ``SOURCE_DATE_EPOCH``
        is honoured) and ``files`` (list of ``{"path", "sha256"}``).
    """
    root = Path(root)
    commit = _git(root, "rev-parse", "HEAD")
    status = _git(root, "status", "--porcelain") if commit else None
    packages = {}
    for name in PROVENANCE_PACKAGES:
        try:
            packages[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            packages[name] = "not installed"
    files = [{"path": str(p), "sha256": _sha256(p)} for p in [*config_files, *extra_files]]
    return {
        "git_commit": commit or "unavailable (not a git checkout, or no commit yet)",
        "git_dirty": None if status is None else bool(status),
        "python": sys.version.split()[0],
        "platform": platform.platform(),
        "packages": packages,
        "run_date": _run_date(),
        "files": files,
    }


# --------------------------------------------------------------------------------------------------
# report


def external_resources(text: str) -> list[str]:
    """Every URL in ``text`` the browser would fetch from the network.

    Ordinary links (``<a href=...>``) are navigation, not resources, and are not listed; everything else
    with a remote ``src``/``href``/``srcset``/``data``/``poster``/``xlink:href``, and remote CSS
    ``url()``/``@import``, is.
    """
    found = []
    for m in _RESOURCE_ATTR.finditer(text):
        if m.group("tag").lower() == "a" and m.group("attr").lower() == "href":
            continue
        if _REMOTE.match(m.group("url")):
            found.append(m.group("url"))
    found += [m.group("url") for m in _CSS_URL.finditer(text) if _REMOTE.match(m.group("url"))]
    return found


def render_report(
    template: str | os.PathLike[str],
    ledger_rows: Sequence[Mapping[str, str]],
    registry: Mapping[str, Any],
    notebooks: Sequence[str | os.PathLike[str]],
    prov: Mapping[str, Any],
    title: str = "Reproduction report",
) -> str:
    """Render the report HTML from the Jinja template (autoescaped; notebook bodies are trusted HTML)."""
    import jinja2
    from markupsafe import Markup

    template = Path(template)
    env = jinja2.Environment(
        loader=jinja2.FileSystemLoader(str(template.parent)),
        autoescape=True,
        undefined=jinja2.StrictUndefined,
        keep_trailing_newline=True,
        trim_blocks=True,
        lstrip_blocks=True,
    )
    table = ledger_table_rows(ledger_rows, registry)
    sections = [notebook_section(p) for p in notebooks]
    for s in sections:
        s["html"] = Markup(s["html"])
    return env.get_template(template.name).render(
        title=title,
        counts=verdict_counts(ledger_rows),
        total=len(ledger_rows),
        verdicts=VERDICTS,
        findings=findings(table),
        claims=table,
        sections=sections,
        provenance=prov,
    )


def write_report(
    html_path: str | os.PathLike[str],
    template: str | os.PathLike[str],
    ledger_path: str | os.PathLike[str],
    registry_path: str | os.PathLike[str],
    notebooks: Sequence[str | os.PathLike[str]],
    config_files: Sequence[str | os.PathLike[str]],
    root: str | os.PathLike[str] = ".",
    claims_copy: str | os.PathLike[str] | None = None,
) -> dict[str, int]:
    """Build the report from the ledger, the registry and the executed notebooks; write it atomically.

    Parameters
    ----------
    html_path : path
        Output HTML file.
    template : path
        Jinja template (``workflow/report/template.html.j2``).
    ledger_path, registry_path : path
        ``results/claims/claims.csv`` and ``config/claims.yaml``.
    notebooks : sequence of path
        Executed notebooks, one report section each, in this order.
    config_files : sequence of path
        Config files listed (with sha256) in the provenance block.
    root : path
        Repository root for the git commit.
    claims_copy : path, optional
        Where to put a byte-for-byte copy of the ledger beside the report.

    Returns
    -------
    dict
        The verdict counts shown in the summary.

    Raises
    ------
    ValueError
        The ledger is malformed or stale, or the rendered HTML would load a remote resource.
    """
    rows = read_ledger(ledger_path)
    registry = load_registry(registry_path)
    prov = provenance(config_files, root=root, extra_files=[registry_path])
    text = render_report(template, rows, registry, notebooks, prov)
    remote = external_resources(text)
    if remote:
        raise ValueError(f"report would load remote resources {remote[:5]}; it must be self-contained")
    atomic_write_text(html_path, text)
    if claims_copy is not None:
        atomic_write_text(claims_copy, Path(ledger_path).read_bytes().decode("utf-8"))
    return verdict_counts(rows)
