"""isolator.report.provenance: git, versions, CPU, config digests and benchmark wall times."""

from __future__ import annotations

import hashlib
import re

import numpy as np
import pytest

from isolator.report.provenance import cpu_info, file_sha256, provenance, read_benchmarks

from ..conftest import ROOT
from .conftest import BENCH_HEADER, CONFIG, SECTIONS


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


def test_cpu_info_reads_the_model_name(tmp_path):
    info = tmp_path / "cpuinfo"
    info.write_text("processor\t: 0\nmodel name\t: Fake CPU 3000\nflags\t: x\n", encoding="utf-8")
    cpu = cpu_info(info)
    assert cpu["model"] == "Fake CPU 3000"
    assert cpu["logical_cpus"] >= cpu["usable_cpus"] >= 1
    assert cpu_info(tmp_path / "absent")["model"]  # no file: platform.processor() or "unknown"


def test_provenance_lists_files_and_honours_source_date_epoch(tmp_path, monkeypatch):
    monkeypatch.setenv("SOURCE_DATE_EPOCH", "86400")
    f = tmp_path / "c.yaml"
    f.write_text("a: 1\n", encoding="utf-8")
    prov = provenance([f], root=tmp_path)  # not a git checkout
    assert prov["run_date"] == "1970-01-02T00:00:00+00:00"
    assert prov["files"] == [{"path": str(f), "sha256": hashlib.sha256(b"a: 1\n").hexdigest()}]
    assert file_sha256(f) == hashlib.sha256(b"a: 1\n").hexdigest()
    assert prov["git_dirty"] is None and prov["git_commit"].startswith("unavailable")
    assert prov["benchmarks"] == [] and prov["wall_seconds_total"] is None
