"""The reproduction report: one self-contained, offline HTML file.

The report is laid out for a reviewer. The main text (``<main id="main-text">``, at most 12 A4 pages when
printed) comes first: a summary (verdict counts as printed and under the errata in force, the three most
important findings with their computed verdicts, the errata table of ``results/claims/errata.csv``), a
compact claims table (one row per claim, anchored ``#claim-<id>``: id, statement, paper, ours, verdict,
under errata; the id links to the claim's evidence ``#ev-<id>``), then one section per stage with its
claims' evidence and its figures (the paper's caption, our figure, the claims it supports, what differs;
metadata from the sections file the report rule passes, ``figures.yaml``, any number of sections). The
marker ``#end-of-main-text`` closes it; the appendix (``#appendix``, the whole report at most 20 pages)
holds, collapsed in ``<details>``, the full ledger, the tables behind each figure and stage, the executed
notebooks' outputs (their headings nested under the report's), the methods (the rule's ``methods.md``,
Jinja then markdown) and the provenance (git commit and dirty flag, config files with their sha256,
package versions, Python, CPU model and cores, run date, wall time per stage from Snakemake's
``benchmark:`` files). :func:`isolator.stages.report.pdf` prints it and counts the pages.

Everything is embedded: images as ``data:`` URIs, CSS inline, no scripts, no web fonts, no MathJax;
LaTeX in markdown cells is left as text; a report that would load anything from the network is refused.

Modules (import the one you need; this package imports none of them, so that reading the sections file
at workflow parse time stays light):

- :mod:`~isolator.report.ledger_view`: ledger rows for display, the summary's findings;
- :mod:`~isolator.report.sections`: the sections file (``load_sections``, ``section_files``) and the
  stage/figure sections built from it;
- :mod:`~isolator.report.notebook`: executing a papermill template, rendering an executed notebook;
- :mod:`~isolator.report.provenance`: git, versions, CPU, config digests, benchmark wall times;
- :mod:`~isolator.report.render`: methods, the template, the remote-resource check.

The report stage (:func:`isolator.stages.report.run`) reads the run's files and calls these; the ledger
itself (reading, writing, verdict counts) is :mod:`isolator.ledger`.
"""
