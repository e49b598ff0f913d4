"""The claims stage: the ledger, one row per registry claim, from every stage's verdicts file."""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from ..ledger import build_ledger, load_registry, verdict_counts

__all__ = ["run"]


def run(registry: str | os.PathLike[str], verdict_files: Sequence[str | os.PathLike[str]]) -> dict[str, Any]:
    """Merge the stages' verdicts with the claims registry.

    Parameters
    ----------
    registry : path
        The claims registry (:func:`isolator.ledger.load_registry`).
    verdict_files : sequence of path
        The verdicts files of the stages of this run (:func:`isolator.ledger.write_verdicts`).

    Returns
    -------
    dict
        ``rows`` (the ledger rows of :func:`isolator.ledger.build_ledger`, for
        :func:`isolator.ledger.write_ledger`) and ``counts`` (rows per verdict).

    Raises
    ------
    ValueError
        An input file does not exist (before anything is read), a verdict names a claim id the
        registry does not hold, or two stages decide the same claim.
    """
    missing = [str(p) for p in [registry, *verdict_files] if not Path(p).is_file()]
    if missing:
        raise ValueError(f"claims stage: input files {missing} do not exist")
    rows = build_ledger(load_registry(registry), list(verdict_files))
    return {"rows": rows, "counts": verdict_counts(rows)}
