"""Shared fixtures of the report tests: an executed fig06 notebook on fake stiffness CSVs, a fake ledger
and the report built over them.

The fig06 notebook is executed once (kernel ``isolator``, registered by the Makefile) on small fake
stiffness CSVs in a temporary directory laid out like the project (results/figures, results/notebooks);
the report is built there (:func:`isolator.stages.report.run`, as the report rule does) from a fake ledger (registry of the project, verdicts invented here), that
executed notebook, the report's sections file and methods text, and a fake benchmark file.
"""

from __future__ import annotations

import contextlib
import csv
import html.parser
from pathlib import Path

import numpy as np
import pytest

from isolator.io import atomic_write_text
from isolator.ledger import Verdict, build_ledger, load_registry, write_ledger, write_verdicts
from isolator.report.notebook import KERNEL, execute_notebook
from isolator.stages.report import run
from isolator.stiffness import balanced_angle_deg, stiffness_ratios

from ..conftest import ROOT

TEMPLATE_NB = ROOT / "notebooks" / "fig06_stiffness.ipynb"
REPORT_TEMPLATE = ROOT / "workflow" / "report" / "template.html.j2"
REGISTRY = ROOT / "config" / "claims.yaml"
CONFIG = ROOT / "config" / "config.yaml"
SECTIONS = ROOT / "workflow" / "report" / "figures.yaml"
METHODS = ROOT / "workflow" / "report" / "methods.md"
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
FIG06_PARAMETERS = ("ratio_curve", "sizing", "out_png", "out_svg")
BENCH_HEADER = "s\th:m:s\tmax_rss\tmax_vms\tmax_uss\tmax_pss\tio_in\tio_out\tmean_load\tcpu_time\n"


def _write_fake_stiffness(d: Path) -> tuple[Path, Path]:
    """Fake stage outputs with the contract's columns (values need only be plausible)."""
    th = np.linspace(10.0, 80.0, 71)
    r1, r2 = stiffness_ratios(th)
    kx = 0.7 / np.tan(np.radians(th)) ** 2
    curve = d / "ratio_curve.csv"
    with open(curve, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["theta_deg", "r_k1", "r_k2", "K_ratio_x_z", "K_ratio_y_z"])
        for row in zip(th, r1, r2, kx, 1.01 * kx, strict=True):
            w.writerow([repr(float(v)) for v in row])
    sizing = d / "sizing.csv"
    rows = [("theta_deg", 34, "deg", "config"), ("theta_balanced_deg", balanced_angle_deg(), "deg", "Eq. 44")]
    rows += [
        (q, 1.0 + i, "N/mm", "fake")
        for i, q in enumerate(
            [
                "k_d",
                "k_z",
                "k_x",
                "k_y",
                "r_k1",
                "r_k2",
                "deformation",
                "l_min",
                "l_max",
                "K_xx",
                "K_yy",
                "K_zz",
                "K_rxrx",
                "K_ryry",
                "K_rzrz",
            ]
        )
    ]
    with open(sizing, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["quantity", "value", "unit", "source"])
        w.writerows(rows)
    return curve, sizing


def require_kernel() -> None:
    """Fail (not skip) when the notebooks' kernel is not registered: `make` registers it."""
    from jupyter_client.kernelspec import KernelSpecManager, NoSuchKernel

    try:
        KernelSpecManager().get_kernel_spec(KERNEL)
    except NoSuchKernel as exc:
        raise RuntimeError(
            f"kernel {KERNEL!r} is not registered; run `.venv/bin/python -m ipykernel install "
            f"--sys-prefix --name {KERNEL}` (make does this)"
        ) from exc


@pytest.fixture(scope="package")
def fig06(tmp_path_factory):
    """Execute the fig06 template (isolator.report.notebook.execute_notebook) on fake CSVs; return the
    paths involved."""
    require_kernel()
    d = tmp_path_factory.mktemp("fig06")
    (d / "results" / "stiffness").mkdir(parents=True)
    curve, sizing = _write_fake_stiffness(d / "results" / "stiffness")
    paths = {
        "ratio_curve": str(curve),
        "sizing": str(sizing),
        "out_png": str(d / "results" / "figures" / "fig06.png"),
        "out_svg": str(d / "results" / "figures" / "fig06.svg"),
    }
    executed = d / "results" / "notebooks" / "fig06_stiffness.ipynb"
    execute_notebook(TEMPLATE_NB, executed, paths, outputs=[paths["out_png"], paths["out_svg"]], cwd=ROOT)
    return {"dir": d, "executed": executed, **paths}


def write_report(html_path: Path, ledger: Path, notebooks, claims_copy: Path | None = None, **kwargs) -> dict:
    """What the report rule does: :func:`isolator.stages.report.run` on the project's template, registry
    and config, then the report (and the ledger copy) written; returns the verdict counts."""
    out = run(REPORT_TEMPLATE, ledger, REGISTRY, notebooks, [CONFIG], root=ROOT, **kwargs)
    atomic_write_text(html_path, out["html"])
    if claims_copy is not None:
        atomic_write_text(claims_copy, out["claims"])
    return out["counts"]


def fake_ledger(d: Path) -> Path:
    """A ledger over the project registry: a few claims decided (all four verdicts), the rest pending."""
    reg = load_registry(REGISTRY)
    ids = [c["id"] for c in reg["claims"]]
    verdicts = [
        Verdict(
            ids[0],
            {"theta_deg": 33.69},
            "not_reproduced",
            "r_k2 = 1 gives 33.69 deg <fake>; see results/stiffness/sizing.csv.",
            abs_error=0.31,
            tolerance=0.5,
        ),
        Verdict(
            ids[1],
            {"stiffness_N_per_mm": 190.6},
            "not_reproduced",
            "Eq. 41 with Eq. 45 gives 190.6 N/mm (fake evidence B).",
            abs_error=89.4,
            tolerance=0.5,
        ),
        Verdict(ids[2], {"deformation_mm": 7.2}, "reproduced", "fake evidence C.", abs_error=0.0, tolerance=0.05),
        Verdict(ids[3], {"l_min_mm": 1.0}, "inconclusive", "fake evidence D: the reading is ambiguous."),
    ]
    vfile = d / "verdicts.json"
    write_verdicts(vfile, verdicts)
    ledger = d / "claims.csv"
    write_ledger(ledger, build_ledger(reg, [vfile]))
    return ledger


class Collector(html.parser.HTMLParser):
    """Collects ledger rows, summary counts and every tag's attributes."""

    def __init__(self) -> None:
        super().__init__(convert_charrefs=True)
        self.tags: list[tuple[str, dict[str, str]]] = []
        self.in_ledger = False
        self.row_ids: list[str] = []
        self.count_verdict: str | None = None
        self.counts: dict[str, int] = {}

    def handle_starttag(self, tag, attrs):
        a = {k: (v or "") for k, v in attrs}
        self.tags.append((tag, a))
        if tag == "table" and "ledger" in a.get("class", "").split():
            self.in_ledger = True
        if self.in_ledger and tag == "tr" and "claim-row" in a.get("class", "").split():
            self.row_ids.append(a.get("id", ""))
        if tag == "span" and "data-verdict" in a:
            self.count_verdict = a["data-verdict"]

    def handle_endtag(self, tag):
        if tag == "table":
            self.in_ledger = False

    def handle_data(self, data):
        if self.count_verdict is not None:
            self.counts[self.count_verdict] = int(data.strip())
            self.count_verdict = None


def parse_html(text: str) -> Collector:
    parsed = Collector()
    parsed.feed(text)
    return parsed


def esc(s: str) -> str:
    return s.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")


@pytest.fixture(scope="package")
def report(fig06):
    """The report over the fake run in fig06["dir"] (built with that directory as working directory, as
    Snakemake does, so the relative paths of the sections file resolve there)."""
    import yaml

    d = fig06["dir"]
    ledger = fake_ledger(d)
    bench = d / "logs" / "benchmarks" / "stiffness" / "stiffness.tsv"
    bench.parent.mkdir(parents=True)
    bench.write_text(BENCH_HEADER + "12.34\t0:00:12\t178.5\t439.0\t107.1\t119.1\t0.00\t0.03\t23.79\t1.55\n")
    config = yaml.safe_load(CONFIG.read_text(encoding="utf-8"))
    out = d / "results" / "report" / "index.html"
    with contextlib.chdir(d):
        counts = write_report(
            out,
            ledger,
            ["results/notebooks/fig06_stiffness.ipynb"],
            claims_copy=d / "results" / "report" / "claims.csv",
            sections=SECTIONS,
            methods=METHODS,
            run_config=config,
            benchmarks=[bench],
            available=["results/figures/fig06.png", "results/stiffness/sizing.csv"],
        )
    text = out.read_text(encoding="utf-8")
    return {
        "dir": d,
        "ledger": ledger,
        "html": text,
        "parsed": parse_html(text),
        "counts": counts,
        "path": out,
        "config": config,
        "bench": bench,
    }
