"""The reproduction report: one self-contained, offline HTML file.

The report has these parts, in this order: a summary (verdict counts, the three most important findings
with their computed verdicts and evidence, and every claim id grouped by verdict), the claims ledger (one
row per claim, anchored ``#claim-<id>``, with a link to the section holding its evidence), one section per
stage and figure (the paper's caption, the claims it supports, our figure, the numbers behind it and what
differs; metadata from the sections file the report rule passes, ``figures.yaml``), the executed
notebooks' outputs inside their stage (code hidden where the cell is tagged), the methods (the rule's
``methods.md``, Jinja then markdown) and the provenance (git commit and dirty flag, config files with
their sha256, package versions, Python, CPU model and cores, run date, wall time per stage from
Snakemake's ``benchmark:`` files).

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
