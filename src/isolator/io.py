"""Input and output shared by the stages and the command line: JSON encoding of numpy values, atomic
writes (never a half-written result), CSV/JSON writers at full float precision, and job logging."""

from __future__ import annotations

import json
import logging
import math
import os
import socket
import tempfile
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:  # pragma: no cover
    import pandas as pd

__all__ = ["to_jsonable", "atomic_write_text", "job_logger", "write_csv", "write_json"]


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


def atomic_write_text(path: str | os.PathLike[str], text: str) -> None:
    """Write ``text`` to ``path`` through a temporary file and a rename (never half-written)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w", encoding="utf-8", newline="") as fh:
            fh.write(text)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp creates 0600; give the file ordinary permissions
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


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
