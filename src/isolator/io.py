"""Input and output shared by the stages and the command line: JSON encoding of numpy values, atomic
writes (never a half-written result), CSV/JSON writers at full float precision, binary column tables
(:func:`write_table` / :func:`read_table`, ``.npz``) for large per-row tables, and job logging."""

from __future__ import annotations

import json
import logging
import math
import os
import socket
import tempfile
import zipfile
from collections.abc import Iterator, Mapping, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:  # pragma: no cover
    import pandas as pd

__all__ = ["to_jsonable", "atomic_write_text", "job_logger", "write_csv", "write_json", "write_table", "read_table"]


def to_jsonable(value: Any) -> Any:
    """Convert numpy scalars/arrays (and nested containers of them) to plain JSON types."""
    if isinstance(value, Mapping):
        return {str(k): to_jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [to_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return to_jsonable(value.tolist())
    if isinstance(value, (np.bool_,)):
        return bool(value)
    if isinstance(value, (np.integer,)):
        return int(value)
    if isinstance(value, (np.floating, float)):
        v = float(value)
        return v if math.isfinite(v) else str(v)
    return value


@contextmanager
def _atomic_file(path: str | os.PathLike[str], binary: bool = False) -> Iterator[Any]:
    """A file handle whose content replaces ``path`` by a rename when the block ends (never half-written)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") if binary else os.fdopen(fd, "w", encoding="utf-8", newline="") as fh:
            yield fh
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp creates 0600; give the file ordinary permissions
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def atomic_write_text(path: str | os.PathLike[str], text: str) -> None:
    """Write ``text`` to ``path`` through a temporary file and a rename (never half-written)."""
    with _atomic_file(path) as fh:
        fh.write(text)


class _JobLogFile(logging.FileHandler):
    """The file handler of a job log (so that a later :func:`job_logger` replaces it on captured loggers)."""


def job_logger(log_path: str | os.PathLike[str] | None, name: str, capture: Sequence[str] = ()) -> logging.Logger:
    """A logger writing to the Snakemake job's log file (and stderr).

    Its first line names the host and, inside a Slurm job, the Slurm job id (``SLURM_JOB_ID``), so
    that a job's log shows where it ran (the cluster test checks it). ``capture`` names other loggers
    (e.g. ``"papermill"``) whose INFO records go to the log file too (not to stderr).
    """
    logger = logging.getLogger(f"isolator.{name}")
    logger.setLevel(logging.INFO)
    logger.handlers.clear()
    fmt = logging.Formatter("%(asctime)s %(levelname)s %(name)s: %(message)s")
    if log_path:
        Path(log_path).parent.mkdir(parents=True, exist_ok=True)
        fh = _JobLogFile(log_path, mode="w", encoding="utf-8")
        fh.setFormatter(fmt)
        logger.addHandler(fh)
        for other in capture:
            captured = logging.getLogger(other)
            captured.setLevel(logging.INFO)
            for old in [h for h in captured.handlers if isinstance(h, _JobLogFile)]:
                captured.removeHandler(old)
            captured.addHandler(fh)
    sh = logging.StreamHandler()
    sh.setFormatter(fmt)
    logger.addHandler(sh)
    slurm_job = os.environ.get("SLURM_JOB_ID")
    where = f"in Slurm job {slurm_job}" if slurm_job else "outside Slurm"
    logger.info("running on host %s %s", socket.gethostname(), where)
    return logger


def write_csv(path: str | os.PathLike[str], df: pd.DataFrame) -> None:
    """Write a DataFrame as CSV atomically, full float precision (``repr``), no index."""
    atomic_write_text(path, df.to_csv(index=False, lineterminator="\n", float_format="%.17g"))


def write_json(path: str | os.PathLike[str], obj: Any) -> None:
    """Write JSON (numpy-aware, sorted keys) atomically."""
    atomic_write_text(path, json.dumps(to_jsonable(obj), indent=2, sort_keys=True) + "\n")


#: Name of the array of a :func:`write_table` file that lists its columns in order.
TABLE_COLUMNS_KEY = "__columns__"
#: Suffix of the array that holds the categories of a string column (the column's array holds the codes).
TABLE_CATEGORIES_SUFFIX = ".categories"


def write_table(path: str | os.PathLike[str], df: pd.DataFrame) -> None:
    """Write a DataFrame as an uncompressed ``.npz`` column table, atomically; exact, no index.

    One array per column, under the column's name: bool, integer and float columns as they are (float64
    bit for bit, NaN and infinities included); string columns as integer codes, with their categories
    (in order of first appearance) in ``<column>.categories``; the column order in ``__columns__``.
    Read it back with :func:`read_table`.

    Raises
    ------
    ValueError
        A column name that is not a non-empty string or clashes with the reserved names, a column of
        another type (dates, complex, mixed objects) or a string column with missing values.
    """
    import pandas as pd

    arrays: dict[str, np.ndarray] = {}
    names = [str(c) for c in df.columns]
    if any(not isinstance(c, str) or not c for c in df.columns) or len(set(names)) != len(names):
        raise ValueError(f"write_table {path}: column names must be distinct non-empty strings; got {list(df.columns)}")
    for name in names:
        if name == TABLE_COLUMNS_KEY or name.endswith(TABLE_CATEGORIES_SUFFIX):
            raise ValueError(f"write_table {path}: column name {name!r} is reserved")
        col = df[name]
        kind = col.dtype.kind
        if kind in "biuf":
            arrays[name] = np.ascontiguousarray(col.to_numpy())
            continue
        if kind not in "OUS" and not isinstance(col.dtype, (pd.CategoricalDtype, pd.StringDtype)):
            raise ValueError(
                f"write_table {path}: column {name!r} has dtype {col.dtype} (expected bool, int, float or str)"
            )
        codes, cats = pd.factorize(col, use_na_sentinel=True)
        if (codes < 0).any():
            raise ValueError(f"write_table {path}: column {name!r} has missing values")
        if not all(isinstance(v, str) for v in cats):
            raise ValueError(f"write_table {path}: column {name!r} holds values that are not strings")
        arrays[name] = codes.astype(np.min_scalar_type(max(len(cats) - 1, 0)))
        arrays[name + TABLE_CATEGORIES_SUFFIX] = np.asarray(list(cats), dtype=str)
    arrays[TABLE_COLUMNS_KEY] = np.asarray(names, dtype=str)
    with _atomic_file(path, binary=True) as fh:
        np.savez(fh, **arrays)


def read_table(path: str | os.PathLike[str], columns: Sequence[str] | None = None) -> pd.DataFrame:
    """Read a table written by :func:`write_table`, checking it; string columns in pandas' string dtype (as from CSV).

    Parameters
    ----------
    path : path-like
        The ``.npz`` file.
    columns : sequence of str, optional
        The columns the table must have, in this order (``None``: any).

    Returns
    -------
    DataFrame

    Raises
    ------
    FileNotFoundError
        No such file.
    ValueError
        Not a table of :func:`write_table` (not an ``.npz``, no column list, a missing array, columns of
        unequal length, codes outside the categories) or other columns than ``columns``; one line.
    """
    import pandas as pd

    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"read_table: {path} does not exist")
    try:
        with np.load(path, allow_pickle=False) as z:
            data = {k: z[k] for k in z.files}
    except (OSError, ValueError, zipfile.BadZipFile, EOFError) as exc:
        raise ValueError(f"read_table: {path} is not an .npz table ({type(exc).__name__}: {exc})") from None
    if TABLE_COLUMNS_KEY not in data:
        raise ValueError(f"read_table: {path} has no {TABLE_COLUMNS_KEY} array (not written by write_table)")
    names = [str(c) for c in data[TABLE_COLUMNS_KEY]]
    if columns is not None and names != list(columns):
        raise ValueError(f"read_table: {path} has columns {names}; expected {list(columns)}")
    out: dict[str, Any] = {}
    for name in names:
        if name not in data:
            raise ValueError(f"read_table: {path} lacks the array of column {name!r}")
        arr = data[name]
        cats = data.get(name + TABLE_CATEGORIES_SUFFIX)
        if arr.ndim != 1:
            raise ValueError(f"read_table: {path}: column {name!r} has shape {arr.shape} (expected 1-D)")
        if cats is not None:
            if arr.dtype.kind not in "iu" or (arr.size and (arr.min() < 0 or arr.max() >= len(cats))):
                raise ValueError(f"read_table: {path}: column {name!r} has codes outside its {len(cats)} categories")
            arr = pd.Series(cats.astype(object)[arr], dtype=str)  # pandas' string dtype, as read_csv gives
        out[name] = arr
    sizes = {len(v) for v in out.values()}
    if len(sizes) > 1:
        raise ValueError(f"read_table: {path}: columns of unequal lengths {sorted(sizes)}")
    return pd.DataFrame(out, columns=names)
