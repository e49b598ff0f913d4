"""Helpers shared by the Snakemake scripts: logging to the job's log file and atomic writers."""

from __future__ import annotations

import json
import logging
import os
from pathlib import Path
from typing import Any

import pandas as pd

from .claims import atomic_write_text, to_jsonable

__all__ = ["job_logger", "write_csv", "write_json", "project_root"]


def project_root() -> Path:
    """The repository root (the folder holding the Snakefile)."""
    return Path(__file__).resolve().parents[2]


def job_logger(log_path: str | os.PathLike[str] | None, name: str) -> logging.Logger:
    """A logger writing to the Snakemake job's log file (and stderr)."""
    logger = logging.getLogger(f"isolator.{name}")
    logger.setLevel(logging.INFO)
    logger.handlers.clear()
    fmt = logging.Formatter("%(asctime)s %(levelname)s %(name)s: %(message)s")
    if log_path:
        Path(log_path).parent.mkdir(parents=True, exist_ok=True)
        fh = logging.FileHandler(log_path, mode="w", encoding="utf-8")
        fh.setFormatter(fmt)
        logger.addHandler(fh)
    sh = logging.StreamHandler()
    sh.setFormatter(fmt)
    logger.addHandler(sh)
    return logger


def write_csv(path: str | os.PathLike[str], df: pd.DataFrame) -> None:
    """Write a DataFrame as CSV atomically, full float precision (``repr``), no index."""
    atomic_write_text(path, df.to_csv(index=False, lineterminator="\n", float_format="%.17g"))


def write_json(path: str | os.PathLike[str], obj: Any) -> None:
    """Write JSON (numpy-aware, sorted keys) atomically."""
    atomic_write_text(path, json.dumps(to_jsonable(obj), indent=2, sort_keys=True) + "\n")
