"""Argument validators of the public API (``check_*``): one-line ``ValueError`` messages naming the argument.

Every public function validates its arguments with these before any work, so a wrong shape, a NaN, an
unknown option or an unknown key fails the same way everywhere. Conventions (units, the order of x) are
in ``docs/equations.md``.
"""

from __future__ import annotations

from collections.abc import Collection, Iterable, Mapping
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["check_array", "check_choice", "check_keys"]


def check_array(
    value: ArrayLike,
    name: str,
    shape: tuple[int | None, ...],
    *,
    batch: bool = False,
    positive: bool = False,
    unit: str = "",
) -> NDArray[np.float64]:
    """A finite float array of the given trailing shape.

    Parameters
    ----------
    value : array_like
        The argument.
    name : str
        Its name in the message.
    shape : tuple of int or None
        Required shape (``None``: any length on that axis); with ``batch`` the required trailing shape,
        any leading (batch) axes allowed.
    batch : bool
        Allow leading axes ``(..., *shape)``.
    positive : bool
        Require every entry > 0.
    unit : str
        Unit named in the message (e.g. ``"mm"``).

    Returns
    -------
    ndarray of float64

    Raises
    ------
    ValueError
        Not numeric, wrong shape, NaN/inf, or (``positive``) an entry <= 0; one line naming ``name``.
    """
    where = f" in {unit}" if unit else ""
    want = "(" + ", ".join("..." if s is None else str(s) for s in shape) + ("," if len(shape) == 1 else "") + ")"
    if batch:
        want = "(..., " + want[1:]
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a numeric array of shape {want}{where}") from None
    tail = arr.shape[arr.ndim - len(shape) :] if arr.ndim >= len(shape) else None
    ok = tail is not None and (batch or arr.ndim == len(shape))
    ok = ok and all(s is None or s == t for s, t in zip(shape, tail or (), strict=False))
    if not ok:
        raise ValueError(f"{name} must have shape {want}{where}; got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} contains NaN or inf")
    if positive and np.any(arr <= 0):
        raise ValueError(f"{name} must be positive{where}; got {arr.tolist() if arr.size <= 12 else 'entries <= 0'}")
    return arr


def check_choice(value: Any, name: str, choices: Iterable[str]) -> str:
    """``value`` if it is one of ``choices``, else a one-line ``ValueError`` listing them."""
    choices = tuple(choices)
    if not isinstance(value, str) or value not in choices:
        raise ValueError(f"{name} must be one of {', '.join(choices)}; got {value!r}")
    return value


def check_keys(mapping: Mapping[str, Any], allowed: Collection[str], what: str) -> Mapping[str, Any]:
    """``mapping`` if all its keys are in ``allowed``, else a ``ValueError`` naming the first unknown key."""
    unknown = [k for k in mapping if k not in allowed]
    if unknown:
        raise ValueError(
            f"{what}: unknown key {unknown[0]!r} (allowed: {', '.join(sorted(map(str, allowed)))})"
        )
    return mapping
