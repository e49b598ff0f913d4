"""The reproduction report: one self-contained, offline HTML file.

The report has these parts, in this order: a summary (verdict counts, the three most important findings
with their computed verdicts and evidence, and every claim id grouped by verdict), the claims ledger (one
row per claim, anchored ``#claim-<id>``, with a link to the section holding its evidence), one section per
stage and figure (the paper's caption, the claims it supports, our figure, the numbers behind it and what
differs; metadata from ``workflow/report/figures.yaml``, see :func:`load_sections`), the executed notebooks'
outputs inside their stage (code hidden where the cell is tagged :data:`HIDE_INPUT_TAGS`), the methods
(``workflow/report/methods.md``, Jinja then markdown) and the provenance (git commit and dirty flag, config
files with their sha256, package versions, Python, CPU model and cores, run date, wall time per stage from
Snakemake's ``benchmark:`` files).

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

from .io import atomic_write_text
from .ledger import LEDGER_COLUMNS, VERDICTS, load_registry

__all__ = [
    "HIDE_INPUT_TAGS",
    "REMOVE_CELL_TAGS",
    "PROVENANCE_PACKAGES",
    "read_ledger",
    "verdict_counts",
    "ledger_table_rows",
    "findings",
    "load_sections",
    "section_files",
    "claim_anchors",
    "file_block",
    "build_sections",
    "read_benchmarks",
    "cpu_info",
    "render_methods",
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
    """Read ``results/claims/claims.csv`` (columns :data:`isolator.ledger.LEDGER_COLUMNS`).

    Raises
    ------
    ValueError
        A column is missing, an id repeats, or a verdict is not one of :data:`isolator.ledger.VERDICTS`.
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
    """Number of ledger rows per verdict, for every verdict of :data:`isolator.ledger.VERDICTS`."""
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


def findings(table_rows: Sequence[Mapping[str, str]], meta: Mapping[str, Any] | None = None) -> list[dict[str, Any]]:
    """The summary's findings.

    With ``meta`` (the parsed ``figures.yaml``, :func:`load_sections`), its ranked ``findings`` list: each
    item is ``{"topic": ..., "claims": [ledger row, ...]}`` with the rows of the claim ids it names, so
    the verdict and evidence shown are the computed ones. Without ``meta``: one item per
    ``not_reproduced`` claim, then per ``inconclusive`` claim (``topic`` = the claim's statement).
    """
    by_id = {r["id"]: dict(r) for r in table_rows}
    if meta is not None and meta.get("findings"):
        return [{"topic": f["topic"], "claims": [by_id[c] for c in f["claims"]]} for f in meta["findings"]]
    order = ("not_reproduced", "inconclusive")
    return [{"topic": r["statement"], "claims": [dict(r)]} for v in order for r in table_rows if r["verdict"] == v]


# --------------------------------------------------------------------------------------------------
# sections (workflow/report/figures.yaml)


def load_sections(path: str | os.PathLike[str], registry: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """Read and check the report's section metadata (``workflow/report/figures.yaml``).

    Parameters
    ----------
    path : path
        The YAML file: ``findings`` (list of ``{topic, claims}``) and ``sections`` (list of ``{id, title,
        paper, claims, notebook?, tables?, figures?}``; a figure is ``{id, number, caption, claims, image,
        tables?, notes?}``; a table is ``{path, caption, where?, columns?, max_rows?}``).
    registry : mapping, optional
        The claims registry; when given, every claim id named must exist in it and every registry claim
        must belong to exactly one section.

    Raises
    ------
    ValueError
        A key is missing, a section or figure id repeats, a figure names a claim its section does not
        hold, or (with ``registry``) a claim id is unknown, unassigned or assigned twice.
    """
    import yaml

    with open(path, encoding="utf-8") as fh:
        meta = yaml.safe_load(fh) or {}
    sections = meta.get("sections")
    if not isinstance(sections, list) or not sections:
        raise ValueError(f"{path}: needs a non-empty list `sections`")
    seen_sec: set[str] = set()
    seen_fig: set[str] = set()
    owner: dict[str, str] = {}
    for s in sections:
        for key in ("id", "title", "paper", "claims"):
            if key not in s:
                raise ValueError(f"{path}: section {s.get('id', '?')!r} lacks key {key!r}")
        if s["id"] in seen_sec:
            raise ValueError(f"{path}: section id {s['id']!r} repeats")
        seen_sec.add(s["id"])
        for c in s["claims"]:
            if c in owner:
                raise ValueError(f"{path}: claim {c} is in sections {owner[c]!r} and {s['id']!r}")
            owner[c] = s["id"]
        for f in s.get("figures", []) or []:
            for key in ("id", "number", "caption", "claims", "image"):
                if key not in f:
                    raise ValueError(f"{path}: figure {f.get('id', '?')!r} lacks key {key!r}")
            if f["id"] in seen_fig:
                raise ValueError(f"{path}: figure id {f['id']!r} repeats")
            seen_fig.add(f["id"])
            stray = sorted(set(f["claims"]) - set(s["claims"]))
            if stray:
                raise ValueError(f"{path}: figure {f['id']} names claims {stray} not in section {s['id']!r}")
    for f in meta.get("findings", []) or []:
        if "topic" not in f or not f.get("claims"):
            raise ValueError(f"{path}: every finding needs a `topic` and a non-empty `claims` list")
    if registry is not None:
        ids = [c["id"] for c in registry["claims"]]
        named = set(owner) | {c for f in meta.get("findings", []) or [] for c in f["claims"]}
        unknown = sorted(named - set(ids))
        unassigned = [i for i in ids if i not in owner]
        if unknown or unassigned:
            raise ValueError(
                f"{path}: claim ids not in the registry {unknown}; registry ids in no section {unassigned}"
            )
    return meta


def section_files(path: str | os.PathLike[str]) -> list[str]:
    """Every figure and table path named by a ``figures.yaml`` (sorted, each once), for the report rule's
    inputs; the metadata is not validated here (:func:`load_sections` does that when the report is built)."""
    import yaml

    with open(path, encoding="utf-8") as fh:
        meta = yaml.safe_load(fh) or {}
    named: set[str] = set()
    for s in meta.get("sections") or []:
        named.update(t["path"] for t in s.get("tables") or [])
        for f in s.get("figures") or []:
            named.add(f["image"])
            named.update(t["path"] for t in f.get("tables") or [])
    return sorted(named)


def claim_anchors(meta: Mapping[str, Any]) -> dict[str, dict[str, str]]:
    """Claim id -> ``{"anchor", "label"}`` of the section holding its evidence (its first figure, if any)."""
    out: dict[str, dict[str, str]] = {}
    for s in meta["sections"]:
        for f in s.get("figures", []) or []:
            for c in f["claims"]:
                out.setdefault(c, {"anchor": f"fig-{f['id']}", "label": _figure_label(f)})
        for c in s["claims"]:
            out.setdefault(c, {"anchor": f"sec-{s['id']}", "label": s["title"]})
    return out


def _figure_label(fig: Mapping[str, Any]) -> str:
    return f"Fig. {fig['number']}" if fig.get("number") is not None else str(fig["id"]).replace("_", " ").capitalize()


def _cell(value: str) -> str:
    """A CSV cell for display: numbers to 6 significant digits, everything else as is."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        return value
    if value.strip().lower() in ("nan", "inf", "-inf", "true", "false"):
        return value
    return f"{v:.6g}"


def _csv_table(path: Path, spec: Mapping[str, Any]) -> str:
    with open(path, encoding="utf-8", newline="") as fh:
        reader = csv.DictReader(fh)
        columns = list(reader.fieldnames or [])
        rows = list(reader)
    where = spec.get("where") or {}
    for col, allowed in where.items():
        if col not in columns:
            raise ValueError(f"table {path}: `where` names column {col!r}, not one of {columns}")
        allowed_text = {str(a) for a in (allowed if isinstance(allowed, list) else [allowed])}
        rows = [r for r in rows if r[col] in allowed_text]
    shown = list(spec.get("columns") or columns)
    missing = [c for c in shown if c not in columns]
    if missing:
        raise ValueError(f"table {path}: `columns` names {missing}, not in {columns}")
    max_rows = int(spec.get("max_rows", 40))
    head = "".join(f"<th>{html.escape(c)}</th>" for c in shown)
    body = "\n".join(
        "<tr>" + "".join(f"<td>{html.escape(_cell(r[c]))}</td>" for c in shown) + "</tr>" for r in rows[:max_rows]
    )
    more = len(rows) - max_rows
    note = f'<p class="note">{more} more rows in the file.</p>' if more > 0 else ""
    return f'<div class="scroll"><table class="data"><thead><tr>{head}</tr></thead><tbody>\n{body}\n</tbody></table></div>{note}'


def file_block(path: str | os.PathLike[str], spec: Mapping[str, Any] | None = None, max_chars: int = 6000) -> str:
    """HTML of one generated file: a CSV as a table (``where``/``columns``/``max_rows`` of ``spec``),
    JSON pretty-printed, anything else as preformatted text (both cut at ``max_chars``)."""
    path = Path(path)
    spec = spec or {}
    if path.suffix == ".csv":
        return _csv_table(path, spec)
    text = path.read_text(encoding="utf-8")
    if path.suffix == ".json":
        text = json.dumps(json.loads(text), indent=1)
    cut = ""
    if len(text) > max_chars:
        cut = f"\n… ({len(text) - max_chars} more characters in the file)"
        text = text[:max_chars]
    return f'<pre class="file">{html.escape(text + cut)}</pre>'


def _image_uri(path: Path) -> str:
    mime = {".png": "image/png", ".svg": "image/svg+xml", ".jpg": "image/jpeg", ".jpeg": "image/jpeg"}.get(
        path.suffix.lower()
    )
    if mime is None:
        raise ValueError(f"figure {path}: not a PNG, SVG or JPEG file")
    return f"data:{mime};base64," + base64.b64encode(path.read_bytes()).decode("ascii")


def _tables(specs: Sequence[Mapping[str, Any]], available: set[str] | None) -> list[dict[str, Any]]:
    out = []
    for spec in specs or []:
        built = Path(spec["path"]).is_file() and (available is None or spec["path"] in available)
        out.append(
            {
                "path": spec["path"],
                "caption": spec.get("caption") or spec["path"],
                "built": built,
                "html": file_block(spec["path"], spec) if built else "",
            }
        )
    return out


def build_sections(
    meta: Mapping[str, Any],
    table_rows: Sequence[Mapping[str, str]],
    notebooks: Sequence[str | os.PathLike[str]] = (),
    available: Sequence[str] | None = None,
) -> tuple[list[dict[str, Any]], list[dict[str, str]]]:
    """The stage/figure sections of the report, and the notebook sections no stage claims.

    Parameters
    ----------
    meta : mapping
        Parsed ``figures.yaml`` (:func:`load_sections`).
    table_rows : sequence of mapping
        Ledger rows of :func:`ledger_table_rows` (verdicts and evidence come from here).
    notebooks : sequence of path
        Executed notebooks of this run; one named by a section is rendered inside it (its images that
        are a figure of the section replaced by a pointer), the others are returned separately.
    available : sequence of str, optional
        Files this run built (the report rule's inputs). A figure or table not in it, or absent, is shown
        as not built, so a stale file from another run is never shown. ``None``: every existing file.

    Returns
    -------
    sections, other_notebooks
    """
    avail = None if available is None else {str(a) for a in available}
    by_id = {r["id"]: r for r in table_rows}
    nb_paths = {str(p): p for p in notebooks}
    used_nb: set[str] = set()
    sections = []
    for s in meta["sections"]:
        figures = []
        shown_images: dict[str, str] = {}
        for f in s.get("figures", []) or []:
            image = Path(f["image"])
            built = image.is_file() and (avail is None or f["image"] in avail)
            claims = [by_id[c] for c in f["claims"] if c in by_id]
            differs = [c for c in claims if c["verdict"] != "reproduced"]
            if built and image.suffix.lower() == ".png":
                shown_images[hashlib.sha256(image.read_bytes()).hexdigest()] = _figure_label(f)
            figures.append(
                {
                    "id": f["id"],
                    "anchor": f"fig-{f['id']}",
                    "label": _figure_label(f),
                    "number": f.get("number"),
                    "caption": f.get("caption"),
                    "image": f["image"],
                    "built": built,
                    "src": _image_uri(image) if built else "",
                    "claims": claims,
                    "differs": differs,
                    "notes": [" ".join(str(n).split()) for n in f.get("notes", []) or []],
                    "tables": _tables(f.get("tables", []), avail),
                }
            )
        notebook = None
        nb = s.get("notebook")
        if nb and nb in nb_paths and Path(nb).is_file():
            notebook = notebook_section(nb_paths[nb], shown_images=shown_images)
            used_nb.add(nb)
        sections.append(
            {
                "id": s["id"],
                "anchor": f"sec-{s['id']}",
                "title": s["title"],
                "paper": s["paper"],
                "claims": [by_id[c] for c in s["claims"] if c in by_id],
                "figures": figures,
                "tables": _tables(s.get("tables", []), avail),
                "notebook": notebook,
                "notebook_expected": nb,
            }
        )
    others = [notebook_section(p) for k, p in nb_paths.items() if k not in used_nb]
    return sections, others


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


def render_output(output: Mapping[str, Any], shown_images: Mapping[str, str] | None = None) -> str:
    """HTML of one notebook output (nbformat v4); images become ``data:`` URIs.

    ``shown_images`` maps the sha256 of a PNG already shown elsewhere in the report to its label; such an
    image is replaced by a one-line pointer instead of being embedded twice.
    """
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
            if mime == "image/png" and shown_images:
                digest = hashlib.sha256(base64.b64decode(re.sub(r"\s+", "", _text(data[mime])))).hexdigest()
                if digest in shown_images:
                    return f'<p class="note">(figure shown above: {html.escape(shown_images[digest])})</p>'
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


def notebook_section(path: str | os.PathLike[str], shown_images: Mapping[str, str] | None = None) -> dict[str, str]:
    """Title, anchor and body HTML of one executed notebook (``shown_images``: see :func:`render_output`).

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
            body += [render_output(o, shown_images) for o in cell.get("outputs", [])]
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


def cpu_info(cpuinfo: str | os.PathLike[str] = "/proc/cpuinfo") -> dict[str, Any]:
    """CPU model (first ``model name`` of ``/proc/cpuinfo``, else :func:`platform.processor`), the number
    of logical CPUs and the number this process may use (its affinity mask)."""
    model = ""
    try:
        for line in Path(cpuinfo).read_text(encoding="utf-8", errors="replace").splitlines():
            key, _, value = line.partition(":")
            if key.strip() in ("model name", "Model", "cpu model", "Hardware"):
                model = value.strip()
                break
    except OSError:
        pass
    try:
        usable = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        usable = os.cpu_count()
    return {"model": model or platform.processor() or "unknown", "logical_cpus": os.cpu_count(), "usable_cpus": usable}


def read_benchmarks(paths: Sequence[str | os.PathLike[str]]) -> list[dict[str, Any]]:
    """Wall time per rule from Snakemake ``benchmark:`` files ``logs/benchmarks/<stage>/<name>.tsv``.

    Returns
    -------
    list of dict
        One per file, in the given order: ``stage``, ``name``, ``path``, ``seconds`` (wall clock, the
        ``s`` column; the mean if the rule was benchmarked with repeats), ``max_rss_mb`` and
        ``cpu_seconds`` (``None`` where Snakemake recorded ``NA``).

    Raises
    ------
    ValueError
        A file lacks the ``s`` column or has no data row.
    """
    out = []
    for p in paths:
        p = Path(p)
        with open(p, encoding="utf-8", newline="") as fh:
            rows = list(csv.DictReader(fh, delimiter="\t"))
        if not rows or "s" not in rows[0]:
            raise ValueError(f"benchmark {p}: expected a Snakemake benchmark TSV with a column 's'")

        def mean(col: str, rows: list[dict[str, str]] = rows) -> float | None:
            vals = []
            for r in rows:
                try:
                    vals.append(float(r.get(col, "")))
                except ValueError:
                    return None
            return sum(vals) / len(vals)

        out.append(
            {
                "stage": p.parent.name,
                "name": p.stem,
                "path": str(p),
                "seconds": mean("s"),
                "max_rss_mb": mean("max_rss"),
                "cpu_seconds": mean("cpu_time"),
            }
        )
    return out


def provenance(
    config_files: Sequence[str | os.PathLike[str]],
    root: str | os.PathLike[str] = ".",
    extra_files: Sequence[str | os.PathLike[str]] = (),
    benchmark_files: Sequence[str | os.PathLike[str]] = (),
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
    benchmark_files : sequence of path
        Snakemake ``benchmark:`` files of the rules of this run (:func:`read_benchmarks`).

    Returns
    -------
    dict
        ``git_commit`` (or a reason it is unavailable), ``git_dirty`` (bool or None), ``python``,
        ``platform``, ``cpu`` (:func:`cpu_info`), ``packages`` (name -> version of
        :data:`PROVENANCE_PACKAGES`), ``all_packages`` (every distribution of the environment),
        ``run_date`` (UTC, ISO 8601; ``SOURCE_DATE_EPOCH`` is honoured), ``files`` (list of
        ``{"path", "sha256"}``), ``benchmarks`` and ``wall_seconds_total``.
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
    every = sorted(
        {(d.metadata["Name"] or "?", d.version) for d in metadata.distributions()}, key=lambda nv: nv[0].lower()
    )
    benchmarks = read_benchmarks(benchmark_files)
    timed = [b["seconds"] for b in benchmarks if b["seconds"] is not None]
    return {
        "git_commit": commit or "unavailable (not a git checkout, or no commit yet)",
        "git_dirty": None if status is None else bool(status),
        "python": sys.version.split()[0],
        "platform": platform.platform(),
        "cpu": cpu_info(),
        "packages": packages,
        "all_packages": [{"name": n, "version": v} for n, v in every],
        "run_date": _run_date(),
        "files": files,
        "benchmarks": benchmarks,
        "wall_seconds_total": sum(timed) if timed else None,
    }


def render_methods(path: str | os.PathLike[str], config: Mapping[str, Any]) -> str:
    """The methods section: ``path`` rendered by Jinja (variable ``config``) and then as markdown (mistune,
    through nbconvert's filter; math stays text), followed by the run's configuration as YAML."""
    import jinja2
    import yaml

    env = jinja2.Environment(undefined=jinja2.StrictUndefined, keep_trailing_newline=True)
    text = env.from_string(Path(path).read_text(encoding="utf-8")).render(config=config)
    dumped = yaml.safe_dump(json.loads(json.dumps(dict(config), default=str)), sort_keys=False)
    return _markdown(text) + (
        '<details class="config" open><summary>Configuration of this run</summary>'
        f'<pre class="file">{html.escape(dumped)}</pre></details>'
    )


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
    meta: Mapping[str, Any] | None = None,
    methods_html: str = "",
    available: Sequence[str] | None = None,
) -> str:
    """Render the report HTML from the Jinja template (autoescaped; generated HTML bodies are trusted).

    ``meta`` is the parsed ``figures.yaml`` (:func:`load_sections`); without it every notebook gets a
    section of its own. ``available``: see :func:`build_sections`.
    """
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
    if meta is not None:
        anchors = claim_anchors(meta)
        sections, others = build_sections(meta, table, notebooks, available)
    else:
        anchors, sections, others = {}, [], [notebook_section(p) for p in notebooks]
    for r in table:
        r["section"] = anchors.get(r["id"])
    for s in sections:
        for blocks in [s["tables"], *[f["tables"] for f in s["figures"]]]:
            for b in blocks:
                b["html"] = Markup(b["html"])
        if s["notebook"]:
            s["notebook"]["html"] = Markup(s["notebook"]["html"])
    for s in others:
        s["html"] = Markup(s["html"])
    by_verdict = {v: [r for r in table if r["verdict"] == v] for v in VERDICTS}
    return env.get_template(template.name).render(
        title=title,
        counts=verdict_counts(ledger_rows),
        total=len(ledger_rows),
        verdicts=VERDICTS,
        findings=findings(table, meta),
        by_verdict=by_verdict,
        claims=table,
        sections=sections,
        notebooks=others,
        methods=Markup(methods_html),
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
    sections_path: str | os.PathLike[str] | None = None,
    methods_path: str | os.PathLike[str] | None = None,
    run_config: Mapping[str, Any] | None = None,
    benchmark_files: Sequence[str | os.PathLike[str]] = (),
    available: Sequence[str] | None = None,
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
    sections_path : path, optional
        ``workflow/report/figures.yaml`` (:func:`load_sections`); without it, one section per notebook.
    methods_path : path, optional
        ``workflow/report/methods.md`` (:func:`render_methods`, with ``run_config``).
    run_config : mapping, optional
        The configuration of the run (methods text and its listing).
    benchmark_files : sequence of path
        Snakemake benchmark files, for the wall time per stage.
    available : sequence of str, optional
        Files built by this run that sections may show (:func:`build_sections`).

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
    meta = load_sections(sections_path, registry) if sections_path is not None else None
    extra = [registry_path] + [p for p in (sections_path, methods_path) if p is not None]
    prov = provenance(config_files, root=root, extra_files=extra, benchmark_files=benchmark_files)
    methods_html = render_methods(methods_path, run_config or {}) if methods_path is not None else ""
    text = render_report(
        template, rows, registry, notebooks, prov, meta=meta, methods_html=methods_html, available=available
    )
    remote = external_resources(text)
    if remote:
        raise ValueError(f"report would load remote resources {remote[:5]}; it must be self-contained")
    atomic_write_text(html_path, text)
    if claims_copy is not None:
        atomic_write_text(claims_copy, Path(ledger_path).read_bytes().decode("utf-8"))
    return verdict_counts(rows)
