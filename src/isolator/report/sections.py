"""The report's stage and figure sections, from the sections metadata file (``figures.yaml``).

The file is presentation metadata only: the paper's captions, which claims each stage and figure
supports, the tables behind a figure and how our plot differs. The report rule passes it;
:func:`section_files` lists the figures and tables it names (the rule's inputs, read at workflow parse
time, so this module imports only the standard library at import time), :func:`load_sections` checks it
and :func:`build_sections` turns it into the sections the template renders.
"""

from __future__ import annotations

import base64
import csv
import html
import json
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from .notebook import notebook_section
from .provenance import file_sha256

__all__ = ["load_sections", "section_files", "claim_anchors", "file_block", "build_sections"]

# The keys a sections file may use, per level (load_sections refuses any other).
_KEYS = {
    "file": ("findings", "sections"),
    "finding": ("topic", "claims"),
    "section": ("id", "title", "paper", "claims", "notebook", "tables", "figures"),
    "figure": ("id", "number", "caption", "claims", "image", "tables", "notes"),
    "table": ("path", "caption", "where", "columns", "max_rows"),
}


def _read_meta(path: str | os.PathLike[str]) -> dict[str, Any]:
    import yaml

    with open(path, encoding="utf-8") as fh:
        return yaml.safe_load(fh) or {}


def load_sections(path: str | os.PathLike[str], registry: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """Read and check the report's section metadata (the sections file the report rule passes).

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
        A key is missing or unknown, a section or figure id repeats, a figure names a claim its section
        does not hold, or (with ``registry``) a claim id is unknown, unassigned or assigned twice.
    """
    from ..checks import check_keys

    meta = _read_meta(path)
    check_keys(meta, _KEYS["file"], str(path))
    sections = meta.get("sections")
    if not isinstance(sections, list) or not sections:
        raise ValueError(f"{path}: needs a non-empty list `sections`")
    for s in sections:
        check_keys(s, _KEYS["section"], f"{path}: section {s.get('id', '?')!r}")
        for t in s.get("tables") or []:
            check_keys(t, _KEYS["table"], f"{path}: a table of section {s.get('id', '?')!r}")
        for f in s.get("figures") or []:
            check_keys(f, _KEYS["figure"], f"{path}: figure {f.get('id', '?')!r}")
            for t in f.get("tables") or []:
                check_keys(t, _KEYS["table"], f"{path}: a table of figure {f.get('id', '?')!r}")
    for f in meta.get("findings") or []:
        check_keys(f, _KEYS["finding"], f"{path}: a finding")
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
    """Every figure and table path named by a sections file (sorted, each once), for the report rule's
    inputs; the metadata is not validated here (:func:`load_sections` does that when the report is built)."""
    meta = _read_meta(path)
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
    heading_offset: int = 0,
) -> tuple[list[dict[str, Any]], list[dict[str, str]]]:
    """The stage/figure sections of the report, and the notebook sections no stage claims.

    Parameters
    ----------
    meta : mapping
        Parsed sections file (:func:`load_sections`).
    table_rows : sequence of mapping
        Ledger rows of :func:`isolator.report.ledger_view.ledger_table_rows` (verdicts and evidence come
        from here).
    notebooks : sequence of path
        Executed notebooks of this run; one named by a section is rendered inside it (its images that
        are a figure of the section replaced by a pointer), the others are returned separately.
    available : sequence of str, optional
        Files this run built (the report rule's inputs). A figure or table not in it, or absent, is shown
        as not built, so a stale file from another run is never shown. ``None``: every existing file.
    heading_offset : int
        Passed to :func:`isolator.report.notebook.notebook_section` (the notebooks' headings nest under
        the report's).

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
                shown_images[file_sha256(image)] = _figure_label(f)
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
            notebook = notebook_section(nb_paths[nb], shown_images=shown_images, heading_offset=heading_offset)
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
    others = [notebook_section(p, heading_offset=heading_offset) for k, p in nb_paths.items() if k not in used_nb]
    return sections, others
