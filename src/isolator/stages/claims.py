"""The claims stage: the ledger, one row per registry claim, from every stage's verdicts file."""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from ..ledger import (
    apply_errata_in_force,
    build_ledger,
    errata_counts,
    errata_table,
    load_errata,
    load_registry,
    verdict_counts,
)

__all__ = ["run"]


def run(
    registry: str | os.PathLike[str],
    verdict_files: Sequence[str | os.PathLike[str]],
    errata: str | os.PathLike[str],
) -> dict[str, Any]:
    """Merge the stages' verdicts with the claims registry.

    Parameters
    ----------
    registry : path
        The claims registry (:func:`isolator.ledger.load_registry`).
    verdict_files : sequence of path
        The verdicts files of the stages of this run (:func:`isolator.ledger.write_verdicts`).
    errata : path
        The errata registry (:func:`isolator.ledger.load_errata`); each stage evaluated the errata
        touching its claims (``Verdict.under``).

    Returns
    -------
    dict
        ``rows`` (the ledger rows of :func:`isolator.ledger.build_ledger`, for
        :func:`isolator.ledger.write_ledger`), ``counts`` (rows per verdict), ``errata`` (rows of
        :func:`isolator.ledger.errata_table`, for :func:`isolator.ledger.write_errata`) and
        ``errata_counts`` (:func:`isolator.ledger.errata_counts`).

    Raises
    ------
    ValueError
        An input file does not exist (before anything is read), a verdict names a claim id the
        registry does not hold, two stages decide the same claim, or an erratum touching a decided
        claim was not evaluated by its stage.
    """
    missing = [str(p) for p in [registry, errata, *verdict_files] if not Path(p).is_file()]
    if missing:
        raise ValueError(f"claims stage: input files {missing} do not exist")
    reg = load_registry(registry)
    err = load_errata(errata, reg)
    rows = build_ledger(reg, list(verdict_files), err)
    table = errata_table(err, rows)
    apply_errata_in_force(rows, table)
    return {"rows": rows, "counts": verdict_counts(rows), "errata": table, "errata_counts": errata_counts(rows, table)}
