"""The comparison of two runs' results (``VOLATILE``: what may differ between two correct runs)."""

from __future__ import annotations

import csv
import fnmatch
import io
import json
import os
import re
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["ALL", "VOLATILE", "compare_results", "volatile_fields"]

#: Marks a file as volatile as a whole: two correct runs need only both have it.
ALL = "*whole file*"

#: What legitimately differs between two correct runs of the same configuration: wall-clock times and
#: provenance. The one list of it, used by the cluster test (tests/cluster/) to check that a Slurm run
#: equals a local run, and meant for any other run-to-run comparison (e.g. reruns, reliability checks).
#: Keys are glob patterns of paths relative to the run directory (``fnmatch``: ``*`` also crosses
#: ``/``); values are ``ALL`` (the whole file) or a set of glob patterns of CSV column names, JSON keys
#: (at any depth, also inside CSV cells that hold JSON) and NPZ array names whose values are ignored; a CSV field pattern
#: ``column@keycolumn=glob`` applies only to rows whose ``keycolumn`` matches ``glob``; in any other
#: (text) file, ``re:REGEX`` blanks the spans REGEX matches. Every pattern whose key matches a path
#: applies to it.
#: Everything else must be equal: CSV and text byte for byte (floats are written with 17 digits),
#: JSON as parsed data, NPZ array by array (dtype, shape, values bit for bit; NaN equals NaN).
VOLATILE: dict[str, str | frozenset[str]] = {
    # the report embeds the provenance (git commit, date, package versions, host) and the notebooks
    "results/report/index.html": ALL,
    # its print: the PDF carries a creation date and the same provenance, which its page counts measure too
    "results/report/report.pdf": ALL,
    "results/report/report_pages.json": frozenset({"pages", "main_pages", "within_limits"}),
    # executed notebooks carry papermill's start/end times and durations in their metadata
    "results/notebooks/*.ipynb": ALL,
    # timing columns/keys of any table or JSON file (fk_timing: the time_ns array of the .npz chunks and
    # study, the time_* columns of summary/ratios/paper_case/tracking.csv; benchmarks), also inside
    # JSON-valued CSV cells (the ledger's reproduced_value), and provenance fields
    "results/*": frozenset(
        {
            "*seconds*",
            "*_ns",
            "*_us",
            "*_ms",
            "time_*",
            "*_time",
            "*_time_*",
            "wall_*",
            "elapsed*",
            "*per_second*",
            "timer_*",
            "tick_*",
            "timestamp*",
            "*_timestamp",
            "started*",
            "finished*",
            "date",
            "hostname",
            "host",
            "slurm_job_id",
            "provenance",
        }
    ),
    # SVG metadata: matplotlib stamps the save time unless savefig(metadata={"Date": None})
    "results/figures/*.svg": frozenset({r"re:<dc:date>[^<]*</dc:date>"}),
    # the ledger rows of the timing claims (F1-F3 state times in ms): their evidence and error quote
    # our measured times; `column@keycolumn=value-glob` makes a column volatile in matching rows only
    "results/*/claims.csv": frozenset({"evidence@id=F[1234]", "abs_error@id=F[1234]", "error_under@id=F[1234]"}),
    # fk_timing: the F4 verdict quotes measured times and ratios (its numeric keys are time_*); the
    # timing figure plots them; the benchmarks are measurements as a whole
    "results/timing/verdicts.json": frozenset({"evidence", "abs_error"}),
    # the same F4 verdict of the timing study rerun on the design study's recommended layout
    "results/design/recommended/timing/verdicts.json": frozenset({"evidence", "abs_error"}),
    "results/figures/timing.*": ALL,
    "results/bench/*": ALL,
}


def volatile_fields(relpath: str, volatile: Mapping[str, str | Iterable[str]] = VOLATILE) -> str | frozenset[str]:
    """What of the file ``relpath`` may differ between two correct runs.

    Parameters
    ----------
    relpath : str
        Path relative to the run directory, with ``/`` separators (e.g. ``results/fk/convergence.csv``).
    volatile : mapping, optional
        Path glob -> ``ALL`` or field globs; defaults to :data:`VOLATILE`.

    Returns
    -------
    str or frozenset of str
        ``ALL`` if the whole file is volatile, else the (possibly empty) set of field-name globs.
    """
    fields: set[str] = set()
    for pattern, spec in volatile.items():
        if fnmatch.fnmatchcase(relpath, pattern):
            if spec == ALL:
                return ALL
            fields.update(spec)
    return frozenset(fields)


def _is_volatile(name: str, fields: frozenset[str]) -> bool:
    return any(fnmatch.fnmatchcase(name, f) for f in fields)


def _compare_csv(a: bytes, b: bytes, fields: frozenset[str]) -> str | None:
    rows_a = list(csv.reader(io.StringIO(a.decode("utf-8"))))
    rows_b = list(csv.reader(io.StringIO(b.decode("utf-8"))))
    if not rows_a or not rows_b:
        return None if rows_a == rows_b else "one file is empty"
    header = rows_a[0]
    if header != rows_b[0]:
        return f"header differs: {header} vs {rows_b[0]}"
    plain = frozenset(f for f in fields if "@" not in f)
    conditional = []  # (column glob, key column index, value glob)
    for f in fields - plain:
        col, _, cond = f.partition("@")
        key, _, value = cond.partition("=")
        if key in header:
            conditional.append((col, header.index(key), value))
    if len(rows_a) != len(rows_b):
        return f"{len(rows_a) - 1} vs {len(rows_b) - 1} rows"
    for n, (ra, rb) in enumerate(zip(rows_a[1:], rows_b[1:], strict=True), start=1):
        if len(ra) != len(rb) or len(ra) != len(header):
            return f"row {n}: {len(ra)} vs {len(rb)} fields ({len(header)} columns)"
        row_fields = plain | {col for col, k, value in conditional if fnmatch.fnmatchcase(ra[k], value)}
        for i, col in enumerate(header):
            if ra[i] == rb[i] or _is_volatile(col, row_fields):
                continue
            if _json_cells_equal(ra[i], rb[i], plain):
                continue
            return f"row {n}, column {col!r}: {ra[i]!r} vs {rb[i]!r}"
    return None


def _json_cells_equal(a: str, b: str, fields: frozenset[str]) -> bool:
    """Whether two CSV cells holding JSON objects/arrays are equal apart from volatile keys."""
    if not (a[:1] in "{[" and b[:1] in "{[" and a and b):
        return False
    try:
        ja, jb = json.loads(a), json.loads(b)
    except ValueError:
        return False
    return _strip_json(ja, fields) == _strip_json(jb, fields)


def _compare_text(a: bytes, b: bytes, fields: frozenset[str]) -> str | None:
    """Byte comparison after blanking the spans of the ``re:`` patterns in ``fields`` (text files)."""
    patterns = [re.compile(f[3:]) for f in fields if f.startswith("re:")]
    if patterns:
        try:
            ta, tb = a.decode("utf-8"), b.decode("utf-8")
        except UnicodeDecodeError:
            return "content differs"
        for pattern in patterns:
            ta, tb = pattern.sub("", ta), pattern.sub("", tb)
        if ta == tb:
            return None
    return "content differs"


def _strip_json(obj: Any, fields: frozenset[str]) -> Any:
    if isinstance(obj, dict):
        return {k: _strip_json(v, fields) for k, v in obj.items() if not _is_volatile(str(k), fields)}
    if isinstance(obj, list):
        return [_strip_json(v, fields) for v in obj]
    return obj


def _compare_npz(path_a: Path, path_b: Path, fields: frozenset[str]) -> str | None:
    with np.load(path_a, allow_pickle=False) as za, np.load(path_b, allow_pickle=False) as zb:
        if sorted(za.files) != sorted(zb.files):
            return f"arrays {sorted(za.files)} vs {sorted(zb.files)}"
        for name in za.files:
            if _is_volatile(name, fields):
                continue
            xa, xb = za[name], zb[name]
            if xa.dtype != xb.dtype or xa.shape != xb.shape:
                return f"array {name!r}: {xa.dtype}{xa.shape} vs {xb.dtype}{xb.shape}"
            if not np.array_equal(xa, xb, equal_nan=xa.dtype.kind in "fc"):
                return f"array {name!r}: values differ"
    return None


def compare_results(
    run_a: str | os.PathLike[str],
    run_b: str | os.PathLike[str],
    subdir: str = "results",
    volatile: Mapping[str, str | Iterable[str]] = VOLATILE,
) -> list[str]:
    """Differences between the results of two runs, apart from what ``volatile`` allows to differ.

    Parameters
    ----------
    run_a, run_b : path-like
        Run directories (each holding ``subdir``).
    subdir : str, optional
        The tree to compare inside each run directory (default ``results``).
    volatile : mapping, optional
        Path glob -> ``ALL`` or field globs (CSV columns, JSON keys); defaults to :data:`VOLATILE`.

    Returns
    -------
    list of str
        One line per difference (``path: what``); empty if the results are equal.

    Raises
    ------
    ValueError
        If ``run_a`` or ``run_b`` has no ``subdir``.

    Notes
    -----
    Files are compared by type: ``.csv`` cell by cell as text (volatile columns skipped), ``.json`` as
    parsed data (volatile keys dropped at any depth), ``.npz`` array by array (volatile arrays skipped),
    anything else byte for byte (after blanking the spans of volatile ``re:`` patterns). A file present in one run only is a difference, even if it is volatile.
    """
    roots = []
    for arg, run in (("run_a", run_a), ("run_b", run_b)):
        root = Path(run) / subdir
        if not root.is_dir():
            raise ValueError(f"{arg}: {root} is not a directory")
        roots.append(root)

    def listing(root: Path) -> set[str]:
        return {p.relative_to(root).as_posix() for p in root.rglob("*") if p.is_file()}

    files_a, files_b = listing(roots[0]), listing(roots[1])
    diffs = [f"{subdir}/{f}: only in {run_a}" for f in sorted(files_a - files_b)]
    diffs += [f"{subdir}/{f}: only in {run_b}" for f in sorted(files_b - files_a)]
    for rel in sorted(files_a & files_b):
        relpath = f"{subdir}/{rel}"
        fields = volatile_fields(relpath, volatile)
        if fields == ALL:
            continue
        pa, pb = roots[0] / rel, roots[1] / rel
        if pa.suffix == ".npz":
            problem = _compare_npz(pa, pb, fields)
        else:
            a, b = pa.read_bytes(), pb.read_bytes()
            if a == b:
                continue
            if pa.suffix == ".csv":
                problem = _compare_csv(a, b, fields)
            elif pa.suffix == ".json":
                ja, jb = _strip_json(json.loads(a), fields), _strip_json(json.loads(b), fields)
                problem = None if ja == jb else "JSON content differs"
            else:
                problem = _compare_text(a, b, fields)
        if problem:
            diffs.append(f"{relpath}: {problem}")
    return diffs
