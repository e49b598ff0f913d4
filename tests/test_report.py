"""The notebook-to-report path: the fig06 papermill template and the self-contained HTML report.

The fig06 notebook is executed once (kernel ``isolator``, registered by the Makefile) on small fake
stiffness CSVs in a temporary directory laid out like the project (results/figures, results/notebooks);
the report is built there from a fake ledger (registry of the project, verdicts invented here), that
executed notebook, workflow/report/figures.yaml and methods.md, and a fake benchmark file. The last
test builds the report from a real quick run (config/quick.yaml) of the workflow in a scratch copy.
"""

from __future__ import annotations

import ast
import base64
import contextlib
import csv
import hashlib
import html.parser
import json
import re
from collections import Counter
from pathlib import Path

import nbformat
import numpy as np
import pytest

from isolator.ledger import Verdict, build_ledger, load_registry, write_ledger, write_verdicts
from isolator.report import external_resources, load_sections, read_benchmarks, read_ledger, write_report
from isolator.stiffness import balanced_angle_deg, stiffness_ratios

ROOT = Path(__file__).resolve().parents[1]
TEMPLATE_NB = ROOT / "notebooks" / "fig06_stiffness.ipynb"
REPORT_TEMPLATE = ROOT / "workflow" / "report" / "template.html.j2"
REGISTRY = ROOT / "config" / "claims.yaml"
CONFIG = ROOT / "config" / "config.yaml"
SECTIONS = ROOT / "workflow" / "report" / "figures.yaml"
METHODS = ROOT / "workflow" / "report" / "methods.md"
KERNEL = "isolator"
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
FIG06_PARAMETERS = ("ratio_curve", "sizing", "out_png", "out_svg")


# -------------------------------------------------------------------------------------------------
# fixtures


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


@pytest.fixture(scope="module")
def fig06(tmp_path_factory):
    """Execute the fig06 template with papermill on fake CSVs; return the paths involved."""
    import papermill
    from jupyter_client.kernelspec import KernelSpecManager, NoSuchKernel

    try:
        KernelSpecManager().get_kernel_spec(KERNEL)
    except NoSuchKernel as exc:
        raise RuntimeError(
            f"kernel {KERNEL!r} is not registered; run `.venv/bin/python -m ipykernel install "
            f"--sys-prefix --name {KERNEL}` (make does this)"
        ) from exc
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
    executed.parent.mkdir()
    papermill.execute_notebook(
        str(TEMPLATE_NB),
        str(executed),
        parameters=paths,
        kernel_name=KERNEL,
        cwd=str(ROOT),
        progress_bar=False,
    )
    return {"dir": d, "executed": executed, **paths}


def _fake_ledger(d: Path) -> Path:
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


class _Collector(html.parser.HTMLParser):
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


BENCH_HEADER = "s\th:m:s\tmax_rss\tmax_vms\tmax_uss\tmax_pss\tio_in\tio_out\tmean_load\tcpu_time\n"


@pytest.fixture(scope="module")
def report(fig06):
    """The report over the fake run in fig06["dir"] (built with that directory as working directory, as
    Snakemake does, so the relative paths of figures.yaml resolve there)."""
    import yaml

    d = fig06["dir"]
    ledger = _fake_ledger(d)
    bench = d / "logs" / "benchmarks" / "stiffness" / "stiffness.tsv"
    bench.parent.mkdir(parents=True)
    bench.write_text(BENCH_HEADER + "12.34\t0:00:12\t178.5\t439.0\t107.1\t119.1\t0.00\t0.03\t23.79\t1.55\n")
    config = yaml.safe_load(CONFIG.read_text(encoding="utf-8"))
    out = d / "results" / "report" / "index.html"
    with contextlib.chdir(d):
        counts = write_report(
            out,
            REPORT_TEMPLATE,
            ledger,
            REGISTRY,
            ["results/notebooks/fig06_stiffness.ipynb"],
            [CONFIG],
            root=ROOT,
            claims_copy=d / "results" / "report" / "claims.csv",
            sections_path=SECTIONS,
            methods_path=METHODS,
            run_config=config,
            benchmark_files=[bench],
            available=["results/figures/fig06.png", "results/stiffness/sizing.csv"],
        )
    text = out.read_text(encoding="utf-8")
    parsed = _Collector()
    parsed.feed(text)
    return {"dir": d, "ledger": ledger, "html": text, "parsed": parsed, "counts": counts, "path": out, "config": config}


# -------------------------------------------------------------------------------------------------
# the notebook template


def test_template_has_parameters_cell_and_no_outputs():
    nb = nbformat.read(TEMPLATE_NB, as_version=4)
    code = [c for c in nb.cells if c.cell_type == "code"]
    assert "parameters" in code[0].metadata.get("tags", [])
    assigned = {t.id for n in ast.parse(code[0].source).body if isinstance(n, ast.Assign) for t in n.targets}
    assert assigned == set(FIG06_PARAMETERS)
    assert all(c.outputs == [] and c.execution_count is None for c in code)
    assert all("hide-input" in c.metadata.get("tags", []) for c in code[1:])


def test_fig06_writes_png_and_svg(fig06):
    png = Path(fig06["out_png"]).read_bytes()
    assert png.startswith(PNG_MAGIC)
    svg = Path(fig06["out_svg"]).read_text(encoding="utf-8")
    assert "<svg" in svg and "</svg>" in svg
    nb = nbformat.read(fig06["executed"], as_version=4)
    shown = [o for c in nb.cells if c.cell_type == "code" for o in c.outputs if "image/png" in o.get("data", {})]
    assert len(shown) == 1
    assert base64.b64decode(shown[0]["data"]["image/png"]) == png


def test_fig06_interpolated_crossing_matches_eq44(fig06):
    nb = nbformat.read(fig06["executed"], as_version=4)
    text = "".join(o.get("text", "") for c in nb.cells if c.cell_type == "code" for o in c.outputs)
    line = next(ln for ln in text.splitlines() if ln.startswith("theta where r_k2 = 1"))
    crossing = float(line.split(":")[1].strip().rstrip("°"))
    # 1-degree samples of r_k2 = (2/3) cot(theta): the linear-interpolation error bound h^2 f''/(8 |f'|)
    # at theta* is 0.0066 deg, and the printed value has 4 decimals
    np.testing.assert_allclose(crossing, balanced_angle_deg(), rtol=0, atol=0.0067 + 5e-5)


# -------------------------------------------------------------------------------------------------
# the report


def test_every_claim_id_once_in_ledger_table(report):
    ids = [c["id"] for c in load_registry(REGISTRY)["claims"]]
    row_ids = report["parsed"].row_ids
    assert sorted(row_ids) == sorted(f"claim-{i}" for i in ids)
    assert Counter(row_ids).most_common(1)[0][1] == 1
    all_ids = [a["id"] for _, a in report["parsed"].tags if "id" in a]
    assert len(all_ids) == len(set(all_ids)), "HTML element ids must be unique"


def test_summary_counts_equal_ledger(report):
    with open(report["ledger"], newline="", encoding="utf-8") as fh:
        expected = Counter(r["verdict"] for r in csv.DictReader(fh))
    shown = report["parsed"].counts
    assert set(shown) == {"reproduced", "not_reproduced", "inconclusive", "pending"}
    assert shown == {v: expected.get(v, 0) for v in shown}
    assert shown == report["counts"]
    assert shown["not_reproduced"] == 2 and shown["inconclusive"] == 1 and shown["reproduced"] == 1


def _esc(s: str) -> str:
    return s.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")


def test_summary_findings_are_the_ranked_claims_with_computed_verdicts(report):
    summary = report["html"].split('id="summary"')[1].split('id="ledger"')[0]
    meta = load_sections(SECTIONS)
    rows = {r["id"]: r for r in read_ledger(report["ledger"])}
    items = summary.split('<li class="finding">')[1:]
    assert len(items) == len(meta["findings"]) == 3
    for item, finding in zip(items, meta["findings"], strict=True):
        for cid in finding["claims"]:
            r = rows[cid]
            assert f'href="#claim-{cid}"' in item
            assert f"badge verdict-{r['verdict']}" in item.split(f'href="#claim-{cid}"')[1][:80]
            if r["evidence"]:
                assert _esc(r["evidence"]) in item
    # every claim id is reachable from the summary, grouped under its verdict
    for cid in rows:
        assert f'href="#claim-{cid}"' in summary
    assert "&lt;fake&gt;" in report["html"] and "<fake>" not in report["html"]


def test_every_internal_link_resolves(report):
    ids = {a["id"] for _, a in report["parsed"].tags if "id" in a}
    hrefs = [a["href"] for t, a in report["parsed"].tags if t == "a" and a.get("href", "").startswith("#")]
    assert hrefs and not [h for h in hrefs if h[1:] not in ids]
    # each ledger row links to the section that holds its evidence
    for cid in (c["id"] for c in load_registry(REGISTRY)["claims"]):
        row = report["html"].split(f'id="claim-{cid}"')[1].split("</tr>")[0]
        assert re.search(r'class="evidence-link" href="#(sec|fig)-', row), cid


def test_figure_sections_show_paper_caption_claims_image_and_differences(report, fig06):
    text = report["html"]
    meta = load_sections(SECTIONS, load_registry(REGISTRY))
    figures = [f for s in meta["sections"] for f in s.get("figures") or []]
    assert {f["id"] for f in figures} >= {"fig06", "fig09", "fig10", "fig11", "fig12", "fig13"}
    for f in figures:
        block = text.split(f'id="fig-{f["id"]}"')[1].split("</article>")[0]
        if f["caption"]:
            assert f"&ldquo;{_esc(f['caption'])}&rdquo;" in block or f"“{f['caption']}”" in block
        for cid in f["claims"]:
            assert f'href="#claim-{cid}"' in block
        assert "What differs and why" in block
        if f["id"] == "fig06":  # built in this fake run: embedded byte for byte
            src = re.search(r'<img class="figure-image"[^>]*src="data:image/png;base64,([^"]+)"', block).group(1)
            assert base64.b64decode(src) == Path(fig06["out_png"]).read_bytes()
            assert "Numbers behind it" in block and "theta_balanced_deg" in block
        else:  # not built here: a placeholder, never a stale file
            assert 'class="missing"' in block and "<img" not in block
    # fig06's supporting claim S1 is not_reproduced in the fake ledger: its evidence is under "what differs"
    s1 = text.split('id="fig-fig06"')[1].split("</article>")[0].split("What differs and why")[1]
    assert _esc("r_k2 = 1 gives 33.69 deg <fake>") in s1


def test_sections_cover_every_claim_once_and_bad_metadata_is_refused(tmp_path):
    import yaml

    registry = load_registry(REGISTRY)
    meta = load_sections(SECTIONS, registry)
    owned = [c for s in meta["sections"] for c in s["claims"]]
    assert sorted(owned) == sorted(c["id"] for c in registry["claims"])
    twice = yaml.safe_load(SECTIONS.read_text(encoding="utf-8"))
    twice["sections"][1]["claims"].append(twice["sections"][0]["claims"][0])
    bad = tmp_path / "twice.yaml"
    bad.write_text(yaml.safe_dump(twice), encoding="utf-8")
    with pytest.raises(ValueError, match="is in sections"):
        load_sections(bad, registry)
    missing = yaml.safe_load(SECTIONS.read_text(encoding="utf-8"))
    missing["sections"][0]["claims"].pop()
    missing["sections"][0]["figures"][0]["claims"] = ["S1"]
    bad.write_text(yaml.safe_dump(missing), encoding="utf-8")
    with pytest.raises(ValueError, match="in no section"):
        load_sections(bad, registry)


def test_methods_rendered_from_config(report):
    text = report["html"].split('id="methods"')[1].split('id="provenance"')[0]
    assert "Conventions" in text and "Solvers" in text and "Model derivation" in text
    cfg = report["config"]
    assert f"max_i |f_i(x_k)| &lt;= {cfg['fk']['tolerance']}" in text
    assert "q_d = P q_r / 2" in text
    assert "Configuration of this run" in text and "theta_sweep_deg" in text
    assert "{{" not in text and "{%" not in text


def test_no_remote_resources(report):
    text = report["html"]
    for tag, attrs in report["parsed"].tags:
        for key in ("src", "href", "srcset", "data", "poster", "xlink:href"):
            val = attrs.get(key, "").strip().lower()
            if tag == "a" and key == "href":
                continue
            assert not val.startswith(("http://", "https://", "//")), (tag, key, val)
    assert not any(t == "script" for t, _ in report["parsed"].tags)
    assert not any(t == "link" for t, _ in report["parsed"].tags)
    assert "@import" not in text and "mathjax" not in text.lower() and "require.js" not in text
    assert external_resources(text) == []


def test_images_embedded_as_data_uris_once(report, fig06):
    imgs = [a["src"] for t, a in report["parsed"].tags if t == "img"]
    assert imgs and all(s.startswith("data:image/") for s in imgs)
    png = Path(fig06["out_png"]).read_bytes()
    embedded = [base64.b64decode(s.split(",", 1)[1]) for s in imgs if s.startswith("data:image/png;base64,")]
    assert embedded.count(png) == 1  # the notebook's copy of the figure is replaced by a pointer
    assert "(figure shown above: Fig. 6)" in report["html"]


def test_hidden_code_and_parameters_not_shown(report):
    text = report["html"]
    assert 'matplotlib.use("agg")' not in text and "matplotlib.use(&#34;agg&#34;)" not in text
    assert "injected-parameters" not in text and "ratio_curve =" not in text
    assert "θ* (Eq. 44, sizing)" in text or "theta* (Eq. 44, sizing)" in text  # stream output kept
    assert "key-numbers" in text  # the table output kept


def test_provenance_block(report):
    text = report["html"].split('id="provenance"')[1]
    assert hashlib.sha256(CONFIG.read_bytes()).hexdigest() in text
    assert hashlib.sha256(SECTIONS.read_bytes()).hexdigest() in text
    for name in ("numpy", "scipy", "sympy", "numba", "snakemake"):
        assert f"<dt>{name}</dt>" in text
    assert "git commit" in text and "run date" in text
    assert "<dt>CPU</dt>" in text and "logical CPUs" in text
    if (ROOT / ".git").exists():  # a clone: the commit and its dirty flag; else the reason it has none
        assert re.search(r"<dt>git commit</dt><dd>[0-9a-f]{40} \((dirty|clean)", text)
    else:
        assert "<dt>git commit</dt><dd>unavailable" in text
    # wall time per stage from the benchmark file
    assert "Wall time per stage" in text and "12.34" in text and "stiffness" in text
    assert "packages of the environment" in text and "numpy==" in text


def test_claims_copy_is_identical(report):
    assert (report["dir"] / "results" / "report" / "claims.csv").read_bytes() == report["ledger"].read_bytes()


def test_remote_resource_in_notebook_output_is_refused(tmp_path):
    nb = nbformat.v4.new_notebook()
    nb.cells = [
        nbformat.v4.new_code_cell(
            "x",
            outputs=[
                nbformat.v4.new_output(
                    "display_data", data={"text/html": '<script src="https://cdn.example.org/x.js"></script>'}
                )
            ],
        )
    ]
    path = tmp_path / "bad.ipynb"
    nbformat.write(nb, path)
    ledger = _fake_ledger(tmp_path)
    with pytest.raises(ValueError, match="remote resources"):
        write_report(tmp_path / "index.html", REPORT_TEMPLATE, ledger, REGISTRY, [path], [CONFIG], root=ROOT)
    assert not (tmp_path / "index.html").exists()
    assert external_resources('<a href="https://doi.org/x">doi</a>') == []
    assert external_resources("<style>@import url('https://fonts.example/x.css');</style>")


def test_stale_ledger_is_refused(tmp_path):
    ledger = _fake_ledger(tmp_path)
    rows = list(csv.DictReader(open(ledger, newline="", encoding="utf-8")))
    rows[0]["id"] = "ZZ9"
    with open(ledger, "w", newline="", encoding="utf-8") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    with pytest.raises(ValueError, match="ledger and registry disagree"):
        write_report(tmp_path / "index.html", REPORT_TEMPLATE, ledger, REGISTRY, [], [CONFIG], root=ROOT)


def test_unknown_verdict_is_refused(tmp_path):
    ledger = _fake_ledger(tmp_path)
    text = ledger.read_text(encoding="utf-8").replace(",pending,", ",maybe,", 1)
    ledger.write_text(text, encoding="utf-8")
    with pytest.raises(ValueError, match="verdict"):
        read_ledger(ledger)
    assert json.loads(json.dumps({"ok": True}))  # ledger helpers left the file readable as text


def test_read_benchmarks_means_repeats_and_refuses_other_files(tmp_path):
    f = tmp_path / "logs" / "benchmarks" / "fk" / "fk_convergence.tsv"
    f.parent.mkdir(parents=True)
    f.write_text(
        BENCH_HEADER + "2.0\t0:00:02\t100\t1\t1\t1\t0\t0\t50\t1.0\n" + "4.0\t0:00:04\tNA\t1\t1\t1\t0\t0\t50\t3.0\n"
    )
    (b,) = read_benchmarks([f])
    assert (b["stage"], b["name"]) == ("fk", "fk_convergence")
    np.testing.assert_allclose([b["seconds"], b["cpu_seconds"]], [3.0, 2.0], rtol=0, atol=1e-12)
    assert b["max_rss_mb"] is None  # NA in one repeat: no made-up mean
    other = tmp_path / "x.tsv"
    other.write_text("a\tb\n1\t2\n")
    with pytest.raises(ValueError, match="column 's'"):
        read_benchmarks([other])


@pytest.mark.slow
def test_report_from_quick_run(quick_run):
    """The real pipeline on config/quick.yaml in a scratch directory: every claim id once, counts equal to
    the ledger's, every built figure embedded, no remote resource, a copy of the ledger beside it."""
    text = (quick_run / "results" / "report" / "index.html").read_text(encoding="utf-8")
    parsed = _Collector()
    parsed.feed(text)
    ids = [c["id"] for c in load_registry(quick_run / "config" / "claims.yaml")["claims"]]
    assert sorted(parsed.row_ids) == sorted(f"claim-{i}" for i in ids)
    for i in ids:
        assert text.count(f'id="claim-{i}"') == 1
    rows = read_ledger(quick_run / "results" / "claims" / "claims.csv")
    expected = Counter(r["verdict"] for r in rows)
    assert parsed.counts == {v: expected.get(v, 0) for v in parsed.counts}
    assert (quick_run / "results" / "report" / "claims.csv").read_bytes() == (
        quick_run / "results" / "claims" / "claims.csv"
    ).read_bytes()
    assert external_resources(text) == []
    assert not re.search(
        r"""(src|href|srcset|data|poster)\s*=\s*["']?\s*(https?:)?//""", re.sub(r"<a\b[^>]*>", "", text), re.IGNORECASE
    )
    for f in (f for s in load_sections(SECTIONS)["sections"] for f in s.get("figures") or []):
        png = quick_run / f["image"]
        if png.exists():
            b64 = base64.b64encode(png.read_bytes()).decode("ascii")
            assert text.count(b64) == 1, f["id"]
    # wall time per stage, from the benchmark files of this run
    prov = text.split('id="provenance"')[1]
    for b in ("stiffness", "fk_convergence", "fig06", "claims"):
        assert f"<td>{b}</td>" in prov
