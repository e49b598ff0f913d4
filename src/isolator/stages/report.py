"""The report stage: the self-contained offline HTML report of a run and the copy of its ledger.

:func:`run` reads the run's ledger, the claims registry, the sections file and the methods text (the
files the report rule passes), collects the provenance and renders the report
(:mod:`isolator.report.render`); it writes nothing, so a report that cannot be built (a stale ledger, a
remote resource) never replaces a good one.
"""

from __future__ import annotations

import csv
import logging
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from ..ledger import ERRATA_COLUMNS, load_registry, read_ledger, verdict_counts
from ..report.provenance import provenance
from ..report.render import check_self_contained, render_methods, render_report
from ..report.sections import load_sections

__all__ = ["run", "pdf", "PAGE_LIMITS"]

#: Printed A4 pages allowed: the main text (up to ``#end-of-main-text``) and the whole report.
PAGE_LIMITS = {"main_pages": 12, "pages": 20}


def run(
    template: str | os.PathLike[str],
    ledger: str | os.PathLike[str],
    registry: str | os.PathLike[str],
    notebooks: Sequence[str | os.PathLike[str]],
    config_files: Sequence[str | os.PathLike[str]],
    sections: str | os.PathLike[str] | None = None,
    methods: str | os.PathLike[str] | None = None,
    run_config: Mapping[str, Any] | None = None,
    benchmarks: Sequence[str | os.PathLike[str]] = (),
    available: Sequence[str] | None = None,
    root: str | os.PathLike[str] = ".",
    log: logging.Logger | None = None,
    errata: str | os.PathLike[str] | None = None,
) -> dict[str, Any]:
    """Build the report of a run.

    Parameters
    ----------
    template : path
        The report's Jinja template.
    ledger, registry : path
        The claims ledger of this run (:func:`isolator.ledger.read_ledger`) and the claims registry.
    notebooks : sequence of path
        The executed notebooks of this run, in this order; each is shown in the section naming it, or in
        one of its own.
    config_files : sequence of path
        The config files of this run (listed with their sha256).
    sections : path, optional
        The sections file (:func:`isolator.report.sections.load_sections`); without it, one section per
        notebook.
    methods : path, optional
        The methods text (:func:`isolator.report.render.render_methods`, with ``run_config``).
    run_config : mapping, optional
        The configuration of this run (methods text and its listing).
    benchmarks : sequence of path
        Snakemake benchmark files of this run's rules (wall time per stage).
    available : sequence of str, optional
        Figures and tables named by the sections file that this run builds
        (:func:`isolator.report.sections.build_sections`); ``None``: every existing file.
    root : path
        Repository root, for the git commit.
    log : logging.Logger, optional
        Where the inputs and the verdict counts are logged.
    errata : path, optional
        The errata table of this run (``results/claims/errata.csv``, :func:`isolator.ledger.write_errata`):
        the summary's errata table and counts under the errata in force.

    Returns
    -------
    dict
        ``html`` (the report), ``claims`` (the ledger's text, to be copied beside it byte for byte) and
        ``counts`` (the verdict counts shown in the summary).

    Raises
    ------
    ValueError
        The ledger is malformed or stale, the sections file is inconsistent with the registry, or the
        report would load a remote resource.
    """
    log = log or logging.getLogger("isolator.report")
    notebooks, config_files, benchmarks = list(notebooks), list(config_files), list(benchmarks)
    available = None if available is None else [str(p) for p in available]
    log.info("ledger %s, registry %s", ledger, registry)
    log.info("notebooks %s", notebooks)
    log.info("config files %s", config_files)
    log.info("figures and tables shown %s", available)
    log.info("benchmarks %s", benchmarks)
    rows = read_ledger(ledger)
    errata_rows = _read_errata(errata) if errata is not None else []
    reg = load_registry(registry)
    meta = load_sections(sections, reg) if sections is not None else None
    extra = [registry] + [p for p in (sections, methods) if p is not None]
    prov = provenance(config_files, root=root, extra_files=extra, benchmark_files=benchmarks)
    methods_html = render_methods(methods, run_config or {}) if methods is not None else ""
    text = render_report(
        template, rows, reg, notebooks, prov, meta=meta, methods_html=methods_html, available=available,
        errata=errata_rows,
    )  # fmt: skip
    check_self_contained(text)
    counts = verdict_counts(rows)
    log.info("verdict counts %s", counts)
    return {"html": text, "claims": Path(ledger).read_bytes().decode("utf-8"), "counts": counts}


def _read_errata(path: str | os.PathLike[str]) -> list[dict[str, str]]:
    """Rows of an errata table; a missing column is an error (a stale table)."""
    with open(path, encoding="utf-8", newline="") as fh:
        reader = csv.DictReader(fh)
        missing = [c for c in ERRATA_COLUMNS if c not in (reader.fieldnames or [])]
        if missing:
            raise ValueError(f"errata table {path}: missing columns {missing}")
        return [dict(r) for r in reader]


def pdf(
    html: str | os.PathLike[str],
    out: str | os.PathLike[str],
    chromium: str | None = None,
    log: logging.Logger | None = None,
) -> dict[str, Any]:
    """Print the report to an A4 PDF with headless Chromium and count its pages with ``pdfinfo``.

    The main text is measured by printing the page again without the appendix (``#appendix``, after the
    ``#end-of-main-text`` marker); see :func:`isolator.browser.print_pdf`.

    Returns
    -------
    dict
        ``pages``, ``main_pages``, ``limits`` (:data:`PAGE_LIMITS`) and ``within_limits``.

    Raises
    ------
    ValueError
        ``html`` has no appendix marker or requested a remote resource.
    """
    from ..browser import print_pdf

    log = log or logging.getLogger("isolator.report")
    counts = print_pdf(html, out, hide_after_main=("#appendix",), chromium=chromium)
    within = all(counts[k] <= v for k, v in PAGE_LIMITS.items())
    log.info("%s: %d pages, main text %d pages (limits %s)", out, counts["pages"], counts["main_pages"], PAGE_LIMITS)
    if not within:
        log.warning("the printed report exceeds its page limits %s: %s", PAGE_LIMITS, counts)
    return {**counts, "limits": dict(PAGE_LIMITS), "within_limits": within}
