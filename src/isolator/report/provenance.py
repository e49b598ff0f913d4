"""What produced the report: git commit and dirty flag, Python and package versions, CPU, run date,
the config files with their sha256, and the wall time per stage from Snakemake's benchmark files."""

from __future__ import annotations

import csv
import hashlib
import os
import platform
import subprocess
import sys
from collections.abc import Sequence
from datetime import UTC, datetime
from importlib import metadata
from pathlib import Path
from typing import Any

__all__ = ["PROVENANCE_PACKAGES", "file_sha256", "cpu_info", "read_benchmarks", "provenance"]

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


def file_sha256(path: str | os.PathLike[str]) -> str:
    """The sha256 of a file's bytes, as hex."""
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
    files = [{"path": str(p), "sha256": file_sha256(p)} for p in [*config_files, *extra_files]]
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
