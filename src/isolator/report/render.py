"""The report rendered: the methods text, the Jinja template over the ledger, the sections and the
notebooks, and the check that nothing in it loads from the network.

The template, the sections file (``figures.yaml``) and the methods text (``methods.md``) are the files
the report rule passes; nothing here knows where they live. :func:`isolator.stages.report.run` reads
the run's files and calls these.
"""

from __future__ import annotations

import html
import json
import os
import re
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from ..ledger import VERDICTS, errata_counts, verdict_counts
from .ledger_view import findings, ledger_table_rows
from .notebook import markdown_html, notebook_section
from .sections import build_sections, claim_anchors

__all__ = ["render_methods", "external_resources", "check_self_contained", "render_report"]

# The notebooks are shown in the appendix under an h3: their own h1 becomes an h4.
_NOTEBOOK_HEADING_OFFSET = 3

# An attribute that makes the browser fetch something: src / href / srcset / data / poster /
# xlink:href, and CSS url(...) / @import.
_RESOURCE_ATTR = re.compile(
    r"""<(?P<tag>[a-zA-Z][\w:-]*)\b[^>]*?\s(?P<attr>src|srcset|href|xlink:href|data|poster)\s*=\s*"""
    r"""(?P<q>["']?)(?P<url>[^"'\s>]+)""",
    re.IGNORECASE,
)
_CSS_URL = re.compile(r"""(?:url\(\s*["']?|@import\s+["'])(?P<url>[^"')\s]+)""", re.IGNORECASE)
_REMOTE = re.compile(r"^\s*(?:https?:)?//", re.IGNORECASE)


def render_methods(path: str | os.PathLike[str], config: Mapping[str, Any]) -> str:
    """The methods section: ``path`` rendered by Jinja (variable ``config``) and then as markdown (mistune,
    through nbconvert's filter; math stays text), followed by the run's configuration as YAML."""
    import jinja2
    import yaml

    env = jinja2.Environment(undefined=jinja2.StrictUndefined, keep_trailing_newline=True)
    text = env.from_string(Path(path).read_text(encoding="utf-8")).render(config=config)
    dumped = yaml.safe_dump(json.loads(json.dumps(dict(config), default=str)), sort_keys=False)
    return markdown_html(text) + (
        '<details class="config"><summary>Configuration of this run</summary>'
        f'<pre class="file">{html.escape(dumped)}</pre></details>'
    )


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
    errata: Sequence[Mapping[str, str]] = (),
) -> str:
    """Render the report HTML from the Jinja template (autoescaped; generated HTML bodies are trusted).

    ``meta`` is the parsed sections file (:func:`isolator.report.sections.load_sections`); without it
    every notebook gets a section of its own. ``available``: see
    :func:`isolator.report.sections.build_sections`. ``errata``: the rows of ``results/claims/errata.csv``
    (:func:`isolator.ledger.errata_table`); the summary counts the claims reproduced under the errata in
    force (:func:`isolator.ledger.errata_counts`).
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
        sections, others = build_sections(meta, table, notebooks, available, heading_offset=_NOTEBOOK_HEADING_OFFSET)
    else:
        anchors, sections, others = (
            {},
            [],
            [notebook_section(p, heading_offset=_NOTEBOOK_HEADING_OFFSET) for p in notebooks],
        )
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
    errata = [dict(e) for e in errata]
    by_id = {r["id"]: r for r in table}
    for e in errata:
        for key in ("claims", "rescues", "breaks", "unchanged"):
            e[key + "_list"] = e.get(key, "").split()
        e["entries"] = {c: by_id[c]["under"].get(e["id"]) for c in e["claims_list"] if c in by_id}
    return env.get_template(template.name).render(
        title=title,
        counts=verdict_counts(ledger_rows),
        errata=errata,
        errata_counts=errata_counts(ledger_rows, errata),
        in_force=[e["id"] for e in errata if e.get("in_force") == "yes"],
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


def check_self_contained(text: str) -> None:
    """Refuse a report that would load anything from the network (:func:`external_resources`).

    Raises
    ------
    ValueError
        ``text`` names a remote resource (the first five are listed).
    """
    remote = external_resources(text)
    if remote:
        raise ValueError(f"report would load remote resources {remote[:5]}; it must be self-contained")
